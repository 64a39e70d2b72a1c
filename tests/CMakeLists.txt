find_package(GTest REQUIRED)
include(GoogleTest)

# One test binary per library folder; each picks up every *_test.cc in its folder, and the
# folders mirror the sources' (tests/fitting tests fitting/, tests/app/cli the CLI in app/cli).
function(wingbeat_test_binary name folder)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*_test.cc)
  if(NOT sources)
    return()
  endif()
  add_executable(${name} ${sources} ${CMAKE_CURRENT_SOURCE_DIR}/test_support.cc)
  target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main wingbeat_warnings)
  target_compile_definitions(${name} PRIVATE
    WINGBEAT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    WINGBEAT_CLI="$<TARGET_FILE:wingbeat>")
  add_dependencies(${name} wingbeat)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

wingbeat_test_binary(core_tests core wingbeat_core)
wingbeat_test_binary(calib_tests calib wingbeat_calib)
wingbeat_test_binary(synth_tests synth wingbeat_synth)
wingbeat_test_binary(cli_tests app/cli wingbeat_synth wingbeat_fitting)
wingbeat_test_binary(fitting_tests fitting wingbeat_fitting wingbeat_synth)
wingbeat_test_binary(solver_bridge_tests solver_bridge wingbeat_solver_bridge wingbeat_synth)
target_compile_definitions(solver_bridge_tests PRIVATE WINGBEAT_MPIEXEC="${MPIEXEC_EXECUTABLE}")
# Navier-Stokes suite: own main (PETSc initialised around GoogleTest) and a 2-rank MPI run.
file(GLOB ns_test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/solver_bridge/ns/*_test.cc)
add_executable(ns_tests ${ns_test_sources} ${CMAKE_CURRENT_SOURCE_DIR}/test_support.cc)
target_link_libraries(ns_tests PRIVATE wingbeat_ns GTest::gtest wingbeat_warnings)
target_compile_definitions(ns_tests PRIVATE WINGBEAT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           WINGBEAT_CLI="$<TARGET_FILE:wingbeat>")
add_dependencies(ns_tests wingbeat)
gtest_discover_tests(ns_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
add_test(NAME ns_tests_mpi2 COMMAND ${CMAKE_COMMAND} -E env OMPI_ALLOW_RUN_AS_ROOT=1
         OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} 2
         --oversubscribe $<TARGET_FILE:ns_tests> --gtest_filter=NsMpi.*)
set_tests_properties(ns_tests_mpi2 PROPERTIES TIMEOUT 600)
# GUI logic (app/gui): QtTest, headless on the offscreen platform.
if(WINGBEAT_BUILD_GUI)
  find_package(Qt6 REQUIRED COMPONENTS Test)
  add_executable(gui_tests ${CMAKE_CURRENT_SOURCE_DIR}/app/gui/gui_test.cc)
  set_target_properties(gui_tests PROPERTIES AUTOMOC ON)
  target_link_libraries(gui_tests PRIVATE wingbeat_gui_core Qt6::Test wingbeat_warnings)
  target_compile_definitions(gui_tests PRIVATE WINGBEAT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                             WINGBEAT_CLI="$<TARGET_FILE:wingbeat>")
  add_dependencies(gui_tests wingbeat)
  add_test(NAME gui_tests COMMAND gui_tests)
  set_tests_properties(gui_tests PROPERTIES ENVIRONMENT "QT_QPA_PLATFORM=offscreen" TIMEOUT 120)
endif()
