add_library(inkpass_graph STATIC
  engine.cpp
  graph.cpp
  graph_edit.cpp
  jsonc.cpp
  node.cpp
  proxy.cpp
)
target_include_directories(inkpass_graph PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(inkpass_graph
  PUBLIC inkpass_core nlohmann_json::nlohmann_json
  PRIVATE inkpass_io inkpass_warnings)
