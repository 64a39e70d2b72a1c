# The wingbeat CLI: one file per subcommand under cli/.
file(GLOB WINGBEAT_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cc)
add_executable(wingbeat ${WINGBEAT_CLI_SOURCES})
target_link_libraries(wingbeat PRIVATE wingbeat_solver_bridge wingbeat_synth CLI11::CLI11
                      wingbeat_warnings)
