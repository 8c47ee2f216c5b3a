# bench: `odgs bench` (library odgs_bench: bench/src, bench/include/odgs/bench) and the Google
# Benchmark programs bench/<name>.cpp -> build/bench/bench_<name> (not run by the tests).
odgs_add_library(odgs_bench ${CMAKE_CURRENT_SOURCE_DIR})
odgs_link(odgs_bench PUBLIC odgs_runtime nlohmann_json::nlohmann_json PRIVATE PkgConfig::HTTPLIB)
target_compile_definitions(odgs_bench PRIVATE ODGS_BUILD_TYPE="${CMAKE_BUILD_TYPE}")

if(ODGS_BUILD_BENCH)
  find_package(benchmark QUIET)
  if(NOT benchmark_FOUND)
    message(STATUS "Google Benchmark not found: bench/ programs are not built (odgs bench's raster and serve sections need them)")
    return()
  endif()
  file(GLOB _bench_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
  foreach(_b IN LISTS _bench_srcs)
    get_filename_component(_n ${_b} NAME_WE)
    add_executable(bench_${_n} ${_b})
    target_link_libraries(bench_${_n} PRIVATE odgs_runtime benchmark::benchmark)
    set_target_properties(bench_${_n} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
  endforeach()
  # Carried to GPU machines by tools/cuda_device_check.sh: only the shared libraries it uses.
  target_link_options(bench_rasterizer_cuda PRIVATE -Wl,--as-needed)
  # bench_serve is an HTTP client of the render service.
  target_link_libraries(bench_serve PRIVATE PkgConfig::HTTPLIB)
endif()
