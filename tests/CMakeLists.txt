# One GoogleTest executable per library: tests/<lib>/*.cpp -> test_<lib>.
include(GoogleTest)
function(odgs_add_test_suite folder)
  file(GLOB _srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*.cpp)
  if(NOT _srcs)
    return()
  endif()
  # test_main.cpp (gtest's main plus the child roles of child_role.h) instead of gtest_main.
  add_executable(test_${folder} ${_srcs} test_main.cpp child_role.cpp)
  target_include_directories(test_${folder} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(test_${folder} PRIVATE ${ARGN} GTest::gtest GTest::gmock)
  gtest_discover_tests(test_${folder} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${folder})
endfunction()

odgs_add_test_suite(capture odgs_capture odgs_synth)
odgs_add_test_suite(synth odgs_synth)
odgs_add_test_suite(slam odgs_slam odgs_synth)
odgs_add_test_suite(splat odgs_splat odgs_synth)
odgs_add_test_suite(runtime odgs_runtime PkgConfig::HTTPLIB)
odgs_add_test_suite(bench odgs_bench)
# The CUDA-against-CPU tests alone, linked with only the shared libraries they use
# (--as-needed), for tools/cuda_device_check.sh to carry to a GPU machine without Debian's
# packages. Not a ctest entry: test_splat runs the same tests.
if(ODGS_WITH_CUDA)
  add_executable(test_cuda_check splat/raster_cuda_test.cpp test_main.cpp child_role.cpp)
  target_include_directories(test_cuda_check PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/splat)
  target_link_libraries(test_cuda_check PRIVATE odgs_splat odgs_synth GTest::gtest GTest::gmock)
  target_link_options(test_cuda_check PRIVATE -Wl,--as-needed)
endif()
target_include_directories(test_bench PRIVATE ${PROJECT_SOURCE_DIR}/bench/src)  # its internal headers

# Parser fuzz targets; their seed corpora run in the default suite (label fuzz).
add_subdirectory(fuzz)

# The CLI lists its subcommands.
add_test(NAME odgs_help COMMAND odgs --help)
set_tests_properties(odgs_help PROPERTIES PASS_REGULAR_EXPRESSION "commands:" LABELS runtime)

# --- capture VM integration test (issue 5; tools/vm/run_vm_test.sh, capture.md §3f) -----
# Boots Debian's stock kernel in QEMU (TCG) with vivid + v4l2loopback and runs odgs's real
# V4L2 backend against them. Label `vm`; exits 77 (SKIP) when qemu or the kernel debs from
# `tools/setup.sh --with-vm-tests` are missing, so the default suite never needs it.
# Not in sanitizer builds: the in-VM probe is linked -static, which ASan and TSan cannot do.
if(NOT ODGS_SANITIZE AND NOT ODGS_TSAN)
set(_odgs_vm_probe_sources
  ${PROJECT_SOURCE_DIR}/tools/vm/vm_probe.cpp
  ${PROJECT_SOURCE_DIR}/capture/src/v4l2_capture.cpp ${PROJECT_SOURCE_DIR}/capture/src/v4l2_sys.cpp
  ${PROJECT_SOURCE_DIR}/capture/src/v4l2_devices.cpp ${PROJECT_SOURCE_DIR}/capture/src/raw_frame.cpp
  ${PROJECT_SOURCE_DIR}/capture/src/euroc_writer.cpp ${PROJECT_SOURCE_DIR}/capture/src/euroc_csv.cpp
  ${PROJECT_SOURCE_DIR}/capture/src/stream_recorder.cpp)
add_executable(capture_vm_probe ${_odgs_vm_probe_sources})   # static, OpenCV-free: runs inside the VM
target_include_directories(capture_vm_probe PRIVATE ${PROJECT_SOURCE_DIR}/capture/include)
target_link_options(capture_vm_probe PRIVATE -static -pthread)
add_executable(capture_vm_host capture/vm/vm_host.cpp)
target_link_libraries(capture_vm_host PRIVATE odgs_capture)
add_test(NAME capture_vm
  COMMAND bash ${PROJECT_SOURCE_DIR}/tools/vm/run_vm_test.sh
          --probe $<TARGET_FILE:capture_vm_probe> --host-tool $<TARGET_FILE:capture_vm_host>
          --work ${CMAKE_CURRENT_BINARY_DIR}/capture_vm)
set_tests_properties(capture_vm PROPERTIES LABELS vm SKIP_RETURN_CODE 77 TIMEOUT 330)
endif()

# The main job end to end on a tiny synthetic log.
add_test(NAME odgs_map_smoke COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/runtime/map_smoke.sh $<TARGET_FILE:odgs>)
set_tests_properties(odgs_map_smoke PROPERTIES LABELS runtime TIMEOUT 120)
# Ctrl-C during odgs map writes the outputs and a checkpoint; --resume continues from it.
add_test(NAME odgs_map_sigint COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/runtime/map_sigint.sh $<TARGET_FILE:odgs>)
set_tests_properties(odgs_map_sigint PROPERTIES LABELS runtime TIMEOUT 180)
# Batch renders with depth and odgs serve over a real socket.
add_test(NAME odgs_render_cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/runtime/render_cli.sh $<TARGET_FILE:odgs>)
set_tests_properties(odgs_render_cli PROPERTIES LABELS runtime TIMEOUT 120)
# The viewer page (GET /) in headless chromium; skipped (exit 77, with the reason) without it.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_FOUND)
  add_test(NAME odgs_viewer_browser COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/runtime/viewer_browser.py
           $<TARGET_FILE:odgs>)
  set_tests_properties(odgs_viewer_browser PROPERTIES LABELS runtime TIMEOUT 180 SKIP_RETURN_CODE 77)
else()
  message(WARNING "python3 not found: the viewer page's browser test (tests/runtime/viewer_browser.py) is not run")
endif()
# odgs bench --quick on the bundled default scene (about 90 s alone): every section's files and
# fields. Without the Google Benchmark programs the raster and serve sections cannot run: the
# test says so and runs the others.
if(TARGET bench_rasterizer AND TARGET bench_serve)
  add_test(NAME odgs_bench_quick COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/runtime/bench_quick.sh $<TARGET_FILE:odgs>)
else()
  message(WARNING "Google Benchmark not built: odgs_bench_quick runs without the raster and serve sections")
  add_test(NAME odgs_bench_quick COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/runtime/bench_quick.sh $<TARGET_FILE:odgs>
           --only train,track,map,peer)
endif()
set_tests_properties(odgs_bench_quick PROPERTIES LABELS runtime TIMEOUT 600)
# Sanitizer builds run ~10x slower: their real-time node runs drop most frames (the check says
# which real-time figures it then does not require).
if(ODGS_SANITIZE OR ODGS_TSAN)
  set_tests_properties(odgs_bench_quick PROPERTIES ENVIRONMENT "ODGS_SLOW_BUILD=1")
endif()
# Every command's --help, exit code 1 with a one-line error for bad input, odgs map --poses track.
add_test(NAME odgs_cli_contract COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/runtime/cli_contract.sh $<TARGET_FILE:odgs>)
set_tests_properties(odgs_cli_contract PROPERTIES LABELS runtime TIMEOUT 120)
