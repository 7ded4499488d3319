# gonio::camera — the Camera interface, its config, factory, discovery and
# --camera spec, and the file-backed backends (file/: image folder, video
# file, synthetic scene). aravis/ (GigE Vision / USB3 Vision, Aravis 0.8),
# v4l2/ (kernel V4L2) and libcamera/ (libcamera 0.0.3) are each built when
# their library or header is found (WITH_ARAVIS, WITH_V4L2, WITH_LIBCAMERA).
# gonio::vision is linked because the synthetic scene's config carries the
# vision truth types and file/synthetic_camera.cpp renders with it; nothing
# else here uses it.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio)
find_package(Threads REQUIRED)

add_library(gonio_camera STATIC
  src/camera_config.cpp
  src/camera_spec.cpp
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

# aravis/: GigE Vision / USB3 Vision cameras through Aravis 0.8 (pkg-config
# aravis-0.8; Debian: libaravis-dev). AUTO builds it when found.
set(WITH_ARAVIS AUTO CACHE STRING "Build the Aravis camera backend (ON, OFF, AUTO)")
set_property(CACHE WITH_ARAVIS PROPERTY STRINGS ON OFF AUTO)
set(GONIO_HAVE_ARAVIS OFF CACHE INTERNAL "the Aravis backend is built")
if(NOT WITH_ARAVIS STREQUAL "OFF")
  find_package(PkgConfig)
  if(PkgConfig_FOUND)
    pkg_check_modules(ARAVIS IMPORTED_TARGET GLOBAL aravis-0.8)
  endif()
  if(ARAVIS_FOUND)
    set(GONIO_HAVE_ARAVIS ON)
  elseif(WITH_ARAVIS STREQUAL "ON")
    message(FATAL_ERROR "WITH_ARAVIS=ON but pkg-config finds no aravis-0.8 (apt install libaravis-dev)")
  endif()
endif()
set(GONIO_HAVE_ARAVIS ${GONIO_HAVE_ARAVIS} CACHE INTERNAL "the Aravis backend is built")
message(STATUS "gonio: Aravis camera backend: ${GONIO_HAVE_ARAVIS}")
if(GONIO_HAVE_ARAVIS)
  target_sources(gonio_camera PRIVATE aravis/aravis_camera.cpp)
  target_compile_definitions(gonio_camera PRIVATE GONIO_WITH_ARAVIS)
  target_link_libraries(gonio_camera PRIVATE PkgConfig::ARAVIS)
endif()

# v4l2/: V4L2 capture devices (USB/UVC, CSI) through the kernel's ioctls
# (linux/videodev2.h; Debian: linux-libc-dev; no libv4l). AUTO builds it when
# the header is found.
set(WITH_V4L2 AUTO CACHE STRING "Build the V4L2 camera backend (ON, OFF, AUTO)")
set_property(CACHE WITH_V4L2 PROPERTY STRINGS ON OFF AUTO)
set(GONIO_HAVE_V4L2 OFF)
if(NOT WITH_V4L2 STREQUAL "OFF")
  include(CheckIncludeFileCXX)
  check_include_file_cxx(linux/videodev2.h GONIO_VIDEODEV2_H)
  if(GONIO_VIDEODEV2_H)
    set(GONIO_HAVE_V4L2 ON)
  elseif(WITH_V4L2 STREQUAL "ON")
    message(FATAL_ERROR "WITH_V4L2=ON but linux/videodev2.h is not found (apt install linux-libc-dev)")
  endif()
endif()
set(GONIO_HAVE_V4L2 ${GONIO_HAVE_V4L2} CACHE INTERNAL "the V4L2 backend is built")
message(STATUS "gonio: V4L2 camera backend: ${GONIO_HAVE_V4L2}")
if(GONIO_HAVE_V4L2)
  # MJPG frames are decoded by libjpeg itself, strictly (v4l2/jpeg_grey.h).
  find_package(JPEG REQUIRED)
  target_sources(gonio_camera PRIVATE v4l2/v4l2_camera.cpp v4l2/v4l2_discovery.cpp
    v4l2/v4l2_util.cpp v4l2/jpeg_grey.cpp)
  target_compile_definitions(gonio_camera PRIVATE GONIO_WITH_V4L2)
  target_link_libraries(gonio_camera PRIVATE JPEG::JPEG)
endif()

# libcamera/: Raspberry Pi-class cameras through libcamera 0.0.3 (pkg-config
# libcamera; Debian: libcamera-dev, plus libcamera-ipa at run time for the
# pipelines' IPA modules). AUTO builds it when found.
set(WITH_LIBCAMERA AUTO CACHE STRING "Build the libcamera camera backend (ON, OFF, AUTO)")
set_property(CACHE WITH_LIBCAMERA PROPERTY STRINGS ON OFF AUTO)
set(GONIO_HAVE_LIBCAMERA OFF)
if(NOT WITH_LIBCAMERA STREQUAL "OFF")
  find_package(PkgConfig)
  if(PkgConfig_FOUND)
    pkg_check_modules(LIBCAMERA IMPORTED_TARGET GLOBAL libcamera)
  endif()
  if(LIBCAMERA_FOUND)
    set(GONIO_HAVE_LIBCAMERA ON)
  elseif(WITH_LIBCAMERA STREQUAL "ON")
    message(FATAL_ERROR "WITH_LIBCAMERA=ON but pkg-config finds no libcamera (apt install libcamera-dev)")
  endif()
endif()
set(GONIO_HAVE_LIBCAMERA ${GONIO_HAVE_LIBCAMERA} CACHE INTERNAL "the libcamera backend is built")
message(STATUS "gonio: libcamera camera backend: ${GONIO_HAVE_LIBCAMERA}")
if(GONIO_HAVE_LIBCAMERA)
  target_sources(gonio_camera PRIVATE libcamera/libcamera_camera.cpp libcamera/libcamera_list.cpp)
  target_compile_definitions(gonio_camera PRIVATE GONIO_WITH_LIBCAMERA)
  target_link_libraries(gonio_camera PRIVATE PkgConfig::LIBCAMERA)
endif()
