# capture: sensors, frames, camera models, logs. Depends on nothing of ours.
odgs_add_library(odgs_capture ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(odgs_capture
  PUBLIC Eigen3::Eigen ${OpenCV_LIBS} Threads::Threads
  PRIVATE PkgConfig::LIBV4L2)
if(LIBCAMERA_FOUND)
  target_link_libraries(odgs_capture PRIVATE PkgConfig::LIBCAMERA)
  target_compile_definitions(odgs_capture PUBLIC ODGS_HAVE_LIBCAMERA=1)
endif()
# The dual-fisheye calibration (dual_fisheye.cpp) is YAML; capture must not depend on runtime.
target_link_libraries(odgs_capture PRIVATE yaml-cpp)
