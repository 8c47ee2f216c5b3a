# Fuzz targets of the parsers that read untrusted files (issue 11): tests/fuzz/fuzz_<t>.cpp.
#  default build: each target is linked with replay_main.cpp and a ctest (fuzz_seeds_<t>,
#                 label fuzz) runs it over its committed seed corpus tests/fuzz/corpus/<t>/;
#  -DODGS_FUZZ=ON (clang; tools/fuzz.sh): libFuzzer + ASan + UBSan fuzzers, everything
#                 compiled with -fsanitize=fuzzer-no-link so the loaders are instrumented.
set(ODGS_FUZZ_TARGETS gaussian_ply point_cloud config trajectory jpeg checkpoint euroc_csv render_request transforms log_tables)
foreach(t ${ODGS_FUZZ_TARGETS})
  if(ODGS_FUZZ)
    add_executable(fuzz_${t} fuzz_${t}.cpp)
    target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
    set(_args ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t} -runs=0)
  else()
    add_executable(fuzz_${t} fuzz_${t}.cpp replay_main.cpp)
    set(_args ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t})
  endif()
  target_link_libraries(fuzz_${t} PRIVATE odgs_runtime)
  set_target_properties(fuzz_${t} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  add_test(NAME fuzz_seeds_${t} COMMAND fuzz_${t} ${_args})
  set_tests_properties(fuzz_seeds_${t} PROPERTIES LABELS fuzz TIMEOUT 60)
endforeach()
add_executable(fuzz_make_seeds make_seeds.cpp)
target_link_libraries(fuzz_make_seeds PRIVATE odgs_splat)
target_compile_definitions(fuzz_make_seeds PRIVATE ODGS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set_target_properties(fuzz_make_seeds PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
