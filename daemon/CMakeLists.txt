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
