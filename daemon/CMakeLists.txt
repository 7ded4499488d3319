# gonio::app — file formats and the command-line logic (linked by the tests);
# gonio — the thin command-line main.
file(GLOB GONIO_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
if(GONIO_APP_SOURCES)
  add_library(gonio_app STATIC ${GONIO_APP_SOURCES})
  add_library(gonio::app ALIAS gonio_app)
  target_include_directories(gonio_app PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(gonio_app PUBLIC gonio::vision yaml-cpp opencv_imgcodecs CLI11::CLI11)
  target_compile_definitions(gonio_app PRIVATE GONIO_VERSION="${PROJECT_VERSION}")
  add_executable(gonio gonio_main.cpp)
  target_link_libraries(gonio PRIVATE gonio::app)
  install(TARGETS gonio RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()

# gonio::daemon — goniod's config, calibration store, axis runners and event
# loop; goniod — its thin main.
if(TARGET gonio_can AND TARGET gonio_modbus AND TARGET gonio_camera)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
  file(GLOB GONIO_DAEMON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/goniod/*.cpp)
  add_library(gonio_daemon STATIC ${GONIO_DAEMON_SOURCES})
  add_library(gonio::daemon ALIAS gonio_daemon)
  target_include_directories(gonio_daemon PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(gonio_daemon PUBLIC gonio::app gonio::camera gonio::can gonio::modbus
    gonio::bus PkgConfig::SYSTEMD Threads::Threads)
  add_executable(goniod goniod_main.cpp)
  target_link_libraries(goniod PRIVATE gonio::daemon)
  install(TARGETS goniod RUNTIME DESTINATION ${CMAKE_INSTALL_SBINDIR})
endif()
