file(GLOB WINGBEAT_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(wingbeat_core ${WINGBEAT_CORE_SOURCES})
target_include_directories(wingbeat_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(wingbeat_core
  PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json opencv_core opencv_imgproc opencv_imgcodecs
         opencv_videoio OpenMP::OpenMP_CXX
  PRIVATE wingbeat_warnings)
target_include_directories(wingbeat_core SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
