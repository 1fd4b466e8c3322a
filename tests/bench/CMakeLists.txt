find_package(benchmark CONFIG REQUIRED)

add_executable(inkpass_io_bench io_bench.cpp)
target_link_libraries(inkpass_io_bench PRIVATE inkpass_io inkpass_core benchmark::benchmark
  OpenImageIO::OpenImageIO inkpass_warnings)
