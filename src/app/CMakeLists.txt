add_executable(inkpass
  main.cpp
  convert_command.cpp
  diff_command.cpp
  info_command.cpp
  render_command.cpp
  comp_command.cpp
  graph_support.cpp
  progress.cpp
  nodes_command.cpp
  validate_command.cpp
)
target_link_libraries(inkpass PRIVATE inkpass_nodes inkpass_graph inkpass_render inkpass_io inkpass_core CLI11::CLI11
  nlohmann_json::nlohmann_json inkpass_warnings)
# inkpass tam (Tonal Art Maps, src/tam)
target_sources(inkpass PRIVATE tam_command.cpp)
target_link_libraries(inkpass PRIVATE inkpass_tam)
# inkpass view (src/view)
target_sources(inkpass PRIVATE view_command.cpp)
target_link_libraries(inkpass PRIVATE inkpass_view)
# inkpass farm (src/farm)
target_sources(inkpass PRIVATE farm_command.cpp)
target_link_libraries(inkpass PRIVATE inkpass_farm)
# inkpass golden (src/golden)
target_sources(inkpass PRIVATE golden_command.cpp)
target_link_libraries(inkpass PRIVATE inkpass_golden)
