# runtime: the odgs executable (CLI, configuration, pipeline). Depends on everything.
file(GLOB _runtime_lib_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
list(FILTER _runtime_lib_srcs EXCLUDE REGEX "/main\\.cpp$")
add_library(odgs_runtime STATIC ${_runtime_lib_srcs})
target_include_directories(odgs_runtime PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(odgs_runtime PUBLIC odgs_capture odgs_slam odgs_splat odgs_synth yaml-cpp nlohmann_json::nlohmann_json
  PRIVATE PkgConfig::HTTPLIB)
target_compile_definitions(odgs_runtime PUBLIC ODGS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Subcommands register themselves (static registrars), so they are compiled
# straight into the executable, never through a static library.
file(GLOB _command_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/commands/*.cpp)
add_executable(odgs ${CMAKE_CURRENT_SOURCE_DIR}/src/main.cpp ${_command_srcs})
target_link_libraries(odgs PRIVATE odgs_runtime odgs_bench)
set_target_properties(odgs PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
