# tests/camera: the file-backed cameras (folder, video, synthetic), their
# config, pacing and fault injection. Timing tests keep to ~1 s each.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio)
file(GLOB GONIO_CAMERA_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
# aravis_camera_test talks to Aravis' fake GigE Vision camera: only WITH_ARAVIS.
if(NOT GONIO_HAVE_ARAVIS)
  list(FILTER GONIO_CAMERA_TESTS EXCLUDE REGEX "aravis_camera_test\\.cpp$")
endif()
foreach(src ${GONIO_CAMERA_TESTS})
  get_filename_component(n ${src} NAME_WE)
  gonio_add_test(camera_${n} PREFIX camera. SOURCES ${src}
    LIBS gonio::camera gonio::vision opencv_imgcodecs opencv_videoio)
  # the vision tests' scenes (tests/vision/synthetic.h), used read-only
  target_include_directories(camera_${n} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
    ${PROJECT_SOURCE_DIR}/tests/vision)
endforeach()
if(GONIO_HAVE_ARAVIS)
  target_link_libraries(camera_aravis_camera_test PRIVATE PkgConfig::ARAVIS)
endif()
