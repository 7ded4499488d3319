# gonio::vision — pure estimation code: no I/O, no clocks, no threads.
file(GLOB GONIO_VISION_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(gonio_vision STATIC ${GONIO_VISION_SOURCES})
add_library(gonio::vision ALIAS gonio_vision)
target_include_directories(gonio_vision PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(gonio_vision PUBLIC gonio::base Eigen3::Eigen Ceres::ceres
  opencv_core opencv_imgproc opencv_calib3d)
target_compile_features(gonio_vision PUBLIC cxx_std_20)
