# gonio::camera — the Camera interface, its config and factory, and the
# file-backed backends (file/: image folder, video file, synthetic scene).
# Hardware backends (v4l2/, libcamera/, aravis/) will sit beside file/.
# gonio::vision is linked because the synthetic scene's config carries the
# vision truth types and file/synthetic_camera.cpp renders with it; nothing
# else here uses it.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio)
find_package(Threads REQUIRED)

add_library(gonio_camera STATIC
  src/camera_config.cpp
  src/trajectory.cpp
  src/factory.cpp
  file/paced_camera.cpp
  file/folder_camera.cpp
  file/video_camera.cpp
  file/synthetic_camera.cpp)
add_library(gonio::camera ALIAS gonio_camera)
target_include_directories(gonio_camera PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(gonio_camera
  PUBLIC gonio::base gonio::vision opencv_core
  PRIVATE opencv_imgproc opencv_imgcodecs opencv_videoio Threads::Threads)
target_compile_features(gonio_camera PUBLIC cxx_std_20)
