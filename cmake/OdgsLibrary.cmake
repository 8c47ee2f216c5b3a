# odgs_add_library(NAME DIR) — one static library per top-level folder.
#  * sources: every DIR/src/**/*.cpp (glob, so adding a file needs no edit here)
#  * public headers: DIR/include/odgs/<folder>/*.h
#  * SIMD policy: files named *_avx2.cpp are built with -mavx2 -mfma, files named
#    *_avx512.cpp with -mavx512f -mavx512bw -mavx512dq -mavx512vl -mfma. Everything else is
#    built for the baseline x86-64 ISA (SSE2), because code that shares Eigen objects
#    with Debian's SSE2-only libopengv must agree with it on alignment. SIMD files must
#    not pass Eigen objects across their boundary (plain arrays / PODs only), and must be
#    called only after a run-time CPU check (__builtin_cpu_supports).
function(odgs_add_library name dir)
  file(GLOB_RECURSE _srcs CONFIGURE_DEPENDS ${dir}/src/*.cpp)
  if(NOT _srcs)
    # A folder whose code has not landed yet: headers only.
    add_library(${name} INTERFACE)
    target_include_directories(${name} INTERFACE ${dir}/include)
    return()
  endif()
  add_library(${name} STATIC ${_srcs})
  target_include_directories(${name} PUBLIC ${dir}/include PRIVATE ${dir}/src)
  foreach(_s IN LISTS _srcs)
    if(_s MATCHES "_avx2\\.cpp$")
      set_source_files_properties(${_s} PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma")
    elseif(_s MATCHES "_avx512\\.cpp$")
      set_source_files_properties(${_s} PROPERTIES COMPILE_OPTIONS "-mavx512f;-mavx512bw;-mavx512dq;-mavx512vl;-mavx2;-mfma")
    endif()
  endforeach()
endfunction()

# target_link_libraries that also works while a library is still header-only (INTERFACE).
function(odgs_link name)
  get_target_property(_type ${name} TYPE)
  if(_type STREQUAL "INTERFACE_LIBRARY")
    set(_args ${ARGN})
    list(REMOVE_ITEM _args PUBLIC PRIVATE INTERFACE)
    target_link_libraries(${name} INTERFACE ${_args})
  else()
    target_link_libraries(${name} ${ARGN})
  endif()
endfunction()
