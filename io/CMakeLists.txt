# gonio::io — the file formats both programs read and write: calibration,
# target, CSV, image folders, atomic writes, and Result<T> for their errors.
file(GLOB GONIO_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(gonio_io STATIC ${GONIO_IO_SOURCES})
add_library(gonio::io ALIAS gonio_io)
target_include_directories(gonio_io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(gonio_io PUBLIC gonio::vision yaml-cpp opencv_imgcodecs)
target_compile_definitions(gonio_io PRIVATE GONIO_VERSION="${PROJECT_VERSION}")
