# The synthetic renderer: the project's own ground truth (frames, calibration targets, truth).
file(GLOB WINGBEAT_SYNTH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
if(WINGBEAT_SYNTH_SOURCES)
  add_library(wingbeat_synth ${WINGBEAT_SYNTH_SOURCES})
  target_link_libraries(wingbeat_synth PUBLIC wingbeat_calib PRIVATE wingbeat_warnings)
else()
  add_library(wingbeat_synth INTERFACE)
  target_link_libraries(wingbeat_synth INTERFACE wingbeat_calib)
endif()
