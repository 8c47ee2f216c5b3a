# slam: bearings, features, OpenGV solvers, Ceres BA, Tracker. Depends on capture.
odgs_add_library(odgs_slam ${CMAKE_CURRENT_SOURCE_DIR})
odgs_link(odgs_slam PUBLIC odgs_capture PRIVATE Ceres::ceres opengv)
