find_package(GTest REQUIRED)
include(GoogleTest)

# One test binary per library folder; each picks up every *_test.cc in its folder.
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
wingbeat_test_binary(cli_tests cli wingbeat_synth)
