cmake_minimum_required(VERSION 3.22)
project(odgs VERSION 0.1.0 LANGUAGES CXX)

# ---------------------------------------------------------------------------
# Build policy (see README "Developer notes"):
#  * C++17, warnings on, no warnings in our code.
#  * No -march=native / -mavx on code that shares Eigen objects with OpenGV
#    (Debian's libopengv is SSE2-only; mixed alignment crashes on free).
#    SIMD kernels live in their own translation units (odgs_simd_sources())
#    that exchange plain arrays only, and are dispatched at run time.
# ---------------------------------------------------------------------------
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(ODGS_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(ODGS_BUILD_TESTS "Build the GoogleTest suites" ON)
option(ODGS_BUILD_BENCH "Build the Google Benchmark programs" ON)

# (CXX only: nvcc takes host warnings through -Xcompiler, see splat/CMakeLists.txt.)
add_compile_options("$<$<COMPILE_LANGUAGE:CXX>:-Wall;-Wextra>")
option(ODGS_FUZZ "Build the parsers' fuzz targets as libFuzzer fuzzers (clang; tools/fuzz.sh)" OFF)
if(ODGS_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "ODGS_FUZZ=ON needs clang: cmake -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang ...")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()
option(ODGS_TSAN "Build with ThreadSanitizer (the threaded pipeline tests: tools/setup.sh --tsan)" OFF)
if(ODGS_TSAN)
  if(ODGS_SANITIZE)
    message(FATAL_ERROR "ODGS_TSAN and ODGS_SANITIZE exclude each other (ThreadSanitizer cannot run with ASan)")
  endif()
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=thread)
endif()
if(ODGS_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio features2d video calib3d)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Ceres REQUIRED)
find_package(opengv REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBV4L2 REQUIRED IMPORTED_TARGET libv4l2)
pkg_check_modules(LIBCAMERA IMPORTED_TARGET libcamera)
# The render service (odgs serve): Debian's libcpp-httplib-dev, a compiled library whose
# header needs the same feature macros it was built with (pkg-config's Cflags carry them).
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)

# CUDA backend of the rasterizer (issue 15): AUTO builds it when a CUDA compiler is found
# (nvcc on PATH, CUDACXX, or the toolkit's default /usr/local/cuda), ON requires it, OFF
# never builds it. A GPU is needed only to run it: "auto" falls back to the CPU at run time.
# Not with the sanitizer / fuzz builds (their flags are for the host compiler).
set(ODGS_CUDA AUTO CACHE STRING "CUDA rasterizer backend: AUTO (when nvcc is found), ON, OFF")
set_property(CACHE ODGS_CUDA PROPERTY STRINGS AUTO ON OFF)
set(ODGS_WITH_CUDA OFF)
if(ODGS_CUDA STREQUAL "ON" OR (ODGS_CUDA STREQUAL "AUTO" AND NOT ODGS_SANITIZE AND NOT ODGS_TSAN AND NOT ODGS_FUZZ))
  include(CheckLanguage)
  if(NOT DEFINED ENV{CUDACXX} AND NOT CMAKE_CUDA_COMPILER AND EXISTS /usr/local/cuda/bin/nvcc)
    set(ENV{CUDACXX} /usr/local/cuda/bin/nvcc)
  endif()
  check_language(CUDA)
  if(CMAKE_CUDA_COMPILER)
    # Ampere (80, 86), Jetson Orin (87), Ada (89), Hopper (90, with PTX for newer GPUs).
    if(NOT DEFINED CMAKE_CUDA_ARCHITECTURES)
      set(CMAKE_CUDA_ARCHITECTURES "80-real;86-real;87-real;89-real;90")
    endif()
    enable_language(CUDA)
    find_package(CUDAToolkit REQUIRED)
    set(ODGS_WITH_CUDA ON)
  elseif(ODGS_CUDA STREQUAL "ON")
    message(FATAL_ERROR "ODGS_CUDA=ON but no CUDA compiler was found: put nvcc on PATH or set CUDACXX")
  endif()
elseif(NOT ODGS_CUDA MATCHES "^(AUTO|ON|OFF)$")
  message(FATAL_ERROR "ODGS_CUDA must be AUTO, ON or OFF (got '${ODGS_CUDA}')")
endif()
message(STATUS "odgs: CUDA rasterizer backend ${ODGS_WITH_CUDA} (ODGS_CUDA=${ODGS_CUDA}, architectures ${CMAKE_CUDA_ARCHITECTURES})")
include(OdgsLibrary)

add_subdirectory(capture)
add_subdirectory(tools/synth)
add_subdirectory(slam)
add_subdirectory(splat)
add_subdirectory(runtime)
add_subdirectory(bench)  # odgs bench's library, and the Google Benchmark programs when found

if(ODGS_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
