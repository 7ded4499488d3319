# gonio::camera — the Camera interface, its config and factory, and the
# file-backed backends (file/: image folder, video file, synthetic scene).
# aravis/ (GigE Vision / USB3 Vision through Aravis 0.8) is built when found
# (WITH_ARAVIS below); v4l2/ and libcamera/ will sit beside it.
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
