# The synthetic renderer: the project's own ground truth (frames, calibration targets, truth).
file(GLOB WINGBEAT_SYNTH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(wingbeat_synth ${WINGBEAT_SYNTH_SOURCES})
target_link_libraries(wingbeat_synth PUBLIC wingbeat_calib PRIVATE wingbeat_warnings)
