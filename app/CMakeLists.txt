# The wingbeat CLI: one file per subcommand under cli/.
file(GLOB WINGBEAT_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cc)
add_executable(wingbeat ${WINGBEAT_CLI_SOURCES})
target_link_libraries(wingbeat PRIVATE wingbeat_fitting wingbeat_solver_bridge wingbeat_synth CLI11::CLI11
                      wingbeat_warnings)

# Plots of an analysis (PNG + SVG through QPainter), headless: Qt Gui + Svg, no widgets.
find_package(Qt6 REQUIRED COMPONENTS Gui Svg)
add_library(wingbeat_plots ${CMAKE_CURRENT_SOURCE_DIR}/plots/plots.cc
            ${CMAKE_CURRENT_SOURCE_DIR}/plots/aero_plots.cc
            ${CMAKE_CURRENT_SOURCE_DIR}/plots/plot_support.cc)
target_link_libraries(wingbeat_plots PUBLIC wingbeat_core wingbeat_solver_bridge Qt6::Gui Qt6::Svg PRIVATE wingbeat_warnings)
target_link_libraries(wingbeat PRIVATE wingbeat_plots)
add_subdirectory(gui)
