# splat: Gaussian model, rasterizers (CPU; CUDA with ODGS_WITH_CUDA), loss, optimiser, Trainer. Depends on capture.
odgs_add_library(odgs_splat ${CMAKE_CURRENT_SOURCE_DIR})
odgs_link(odgs_splat PUBLIC odgs_capture Threads::Threads)
# yaml-cpp reads nerfstudio transforms.json (JSON is a subset of YAML 1.2).
odgs_link(odgs_splat PRIVATE yaml-cpp)

if(ODGS_WITH_CUDA)
  target_sources(odgs_splat PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/cuda/raster_cuda.cu)
  target_compile_definitions(odgs_splat PRIVATE ODGS_WITH_CUDA)
  # --expt-relaxed-constexpr: std::min / std::max in the shared host-device maths.
  target_compile_options(odgs_splat PRIVATE
    $<$<COMPILE_LANGUAGE:CUDA>:--expt-relaxed-constexpr -Xcompiler=-Wall,-Wextra>)
  set_target_properties(odgs_splat PROPERTIES CUDA_STANDARD 17 CUDA_STANDARD_REQUIRED ON)
  odgs_link(odgs_splat PUBLIC CUDA::cudart_static)
endif()
