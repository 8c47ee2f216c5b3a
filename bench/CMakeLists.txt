# Google Benchmark programs: bench/<name>.cpp -> bench_<name>. Not run by the tests.
file(GLOB _bench_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(_b IN LISTS _bench_srcs)
  get_filename_component(_n ${_b} NAME_WE)
  add_executable(bench_${_n} ${_b})
  target_link_libraries(bench_${_n} PRIVATE odgs_runtime benchmark::benchmark)
  set_target_properties(bench_${_n} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
endforeach()
# bench_serve is an HTTP client of the render service.
target_link_libraries(bench_serve PRIVATE PkgConfig::HTTPLIB)
