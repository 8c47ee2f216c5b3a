# One GoogleTest executable per library: tests/<lib>/*.cpp -> test_<lib>.
include(GoogleTest)
function(odgs_add_test_suite folder)
  file(GLOB _srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*.cpp)
  if(NOT _srcs)
    return()
  endif()
  add_executable(test_${folder} ${_srcs})
  target_include_directories(test_${folder} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(test_${folder} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main GTest::gmock)
  gtest_discover_tests(test_${folder} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${folder})
endfunction()

odgs_add_test_suite(capture odgs_capture odgs_synth)
odgs_add_test_suite(synth odgs_synth)
odgs_add_test_suite(slam odgs_slam odgs_synth)
odgs_add_test_suite(splat odgs_splat odgs_synth)
odgs_add_test_suite(runtime odgs_runtime)

# The CLI lists its subcommands.
add_test(NAME odgs_help COMMAND odgs --help)
set_tests_properties(odgs_help PROPERTIES PASS_REGULAR_EXPRESSION "commands:" LABELS runtime)
