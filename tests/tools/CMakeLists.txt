# tests/tools: programs the tests and benchmarks run as peers.
# fake_gige_camera: Aravis' fake GigE Vision camera serving rendered target
# images at known angles (goniod's end-to-end test and bench through Aravis).
if(GONIO_HAVE_ARAVIS)
  add_executable(fake_gige_camera fake_gige_camera.cpp)
  target_link_libraries(fake_gige_camera PRIVATE gonio::io gonio::vision PkgConfig::ARAVIS
    CLI11::CLI11)
endif()
