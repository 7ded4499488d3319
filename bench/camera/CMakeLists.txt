# File-backed camera throughput (google benchmark); see folder_camera_bench.cpp.
if(TARGET gonio::camera)
  add_executable(folder_camera_bench folder_camera_bench.cpp)
  target_link_libraries(folder_camera_bench PRIVATE gonio::camera opencv_imgcodecs
    benchmark::benchmark)
endif()
