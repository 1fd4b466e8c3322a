find_package(benchmark CONFIG REQUIRED)

add_executable(inkpass_io_bench io_bench.cpp)
target_link_libraries(inkpass_io_bench PRIVATE inkpass_io inkpass_core benchmark::benchmark
  OpenImageIO::OpenImageIO inkpass_warnings)

add_executable(inkpass_render_bench render_bench.cpp)
target_include_directories(inkpass_render_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(inkpass_render_bench PRIVATE inkpass_render inkpass_core benchmark::benchmark
  inkpass_warnings)

add_executable(inkpass_tam_bench tam_bench.cpp)
target_link_libraries(inkpass_tam_bench PRIVATE inkpass_tam inkpass_core benchmark::benchmark
  inkpass_warnings)

add_executable(inkpass_comp_bench comp_bench.cpp)
target_link_libraries(inkpass_comp_bench PRIVATE inkpass_nodes inkpass_graph inkpass_io inkpass_core
  inkpass_render benchmark::benchmark inkpass_warnings)
# The toon benchmark renders its 1080p AOVs from the bundled sample once.
target_compile_definitions(inkpass_comp_bench PRIVATE INKPASS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
