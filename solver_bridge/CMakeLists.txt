# Aerodynamics of measured kinematics: the case, the quasi-steady model and the bundled
# Navier–Stokes solver (ns/) behind one AeroBackend interface.
add_subdirectory(ns)
file(GLOB WINGBEAT_SOLVER_BRIDGE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(wingbeat_solver_bridge ${WINGBEAT_SOLVER_BRIDGE_SOURCES})
target_link_libraries(wingbeat_solver_bridge PUBLIC wingbeat_core wingbeat_ns PRIVATE wingbeat_warnings)
