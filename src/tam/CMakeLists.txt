add_library(inkpass_tam STATIC
  cache.cpp
  folder.cpp
  generate.cpp
  metrics.cpp
  params.cpp
  pool.cpp
  raster.cpp
)
target_include_directories(inkpass_tam PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(inkpass_tam
  PUBLIC inkpass_core nlohmann_json::nlohmann_json
  PRIVATE inkpass_io inkpass_warnings)
