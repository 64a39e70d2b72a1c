# wingbeat-gui (issue #8): the logic (session, fit worker, overlay, calibration view) is a
# widget-free library the QtTest suite (tests/app/gui/) drives headless; the widgets live only in
# the executable.
if(NOT WINGBEAT_BUILD_GUI)
  return()
endif()
find_package(Qt6 REQUIRED COMPONENTS Core Gui Widgets)

add_library(wingbeat_gui_core
  ${CMAKE_CURRENT_SOURCE_DIR}/session.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/fit_worker.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/overlay.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/calibration_view.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/session.h
  ${CMAKE_CURRENT_SOURCE_DIR}/fit_worker.h)
set_target_properties(wingbeat_gui_core PROPERTIES AUTOMOC ON)
target_link_libraries(wingbeat_gui_core PUBLIC wingbeat_fitting wingbeat_plots Qt6::Core Qt6::Gui
                      PRIVATE wingbeat_warnings)

add_executable(wingbeat-gui
  ${CMAKE_CURRENT_SOURCE_DIR}/main.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/main_window.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/main_window.h
  ${CMAKE_CURRENT_SOURCE_DIR}/image_view.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/image_view.h
  ${CMAKE_CURRENT_SOURCE_DIR}/timeline_widget.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/timeline_widget.h
  ${CMAKE_CURRENT_SOURCE_DIR}/dialogs.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/dialogs.h)
set_target_properties(wingbeat-gui PROPERTIES AUTOMOC ON)
target_link_libraries(wingbeat-gui PRIVATE wingbeat_gui_core Qt6::Widgets wingbeat_warnings)
