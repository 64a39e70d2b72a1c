# The body and wing model fitted to the three views per frame, and the batch over a recording.
file(GLOB WINGBEAT_FITTING_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(wingbeat_fitting ${WINGBEAT_FITTING_SOURCES})
target_link_libraries(wingbeat_fitting PUBLIC wingbeat_calib
                      PRIVATE wingbeat_warnings wingbeat_autodiff_inlining)
