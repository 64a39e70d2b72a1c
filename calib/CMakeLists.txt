file(GLOB WINGBEAT_CALIB_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(wingbeat_calib ${WINGBEAT_CALIB_SOURCES})
target_link_libraries(wingbeat_calib PUBLIC wingbeat_core Ceres::ceres opencv_calib3d opencv_features2d
                      PRIVATE wingbeat_warnings wingbeat_autodiff_inlining)
