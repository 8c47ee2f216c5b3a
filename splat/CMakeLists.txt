# splat: Gaussian model, rasterizers (CPU; CUDA later), loss, optimiser, Trainer. Depends on capture.
odgs_add_library(odgs_splat ${CMAKE_CURRENT_SOURCE_DIR})
odgs_link(odgs_splat PUBLIC odgs_capture Threads::Threads)
# yaml-cpp reads nerfstudio transforms.json (JSON is a subset of YAML 1.2).
odgs_link(odgs_splat PRIVATE yaml-cpp)
