add_executable(can_publish can_publish.cpp)
target_link_libraries(can_publish PRIVATE gonio::can benchmark::benchmark)
