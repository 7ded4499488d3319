# gonio::daemon — goniod's config, calibration store, axis runners and event
# loop; goniod — its thin main.
if(TARGET gonio_can AND TARGET gonio_modbus AND TARGET gonio_camera)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
  file(GLOB GONIO_DAEMON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
  add_library(gonio_daemon STATIC ${GONIO_DAEMON_SOURCES})
  add_library(gonio::daemon ALIAS gonio_daemon)
  target_include_directories(gonio_daemon PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(gonio_daemon PUBLIC gonio::base gonio::io gonio::camera gonio::can gonio::modbus
    gonio::bus PkgConfig::SYSTEMD Threads::Threads)
  add_executable(goniod main.cpp)
  target_link_libraries(goniod PRIVATE gonio::daemon)
  install(TARGETS goniod RUNTIME DESTINATION ${CMAKE_INSTALL_SBINDIR})
endif()
