# The farm: a shot cut into chunks, Slurm job-array scripts, per-frame status (docs/farm.md).
add_library(inkpass_farm STATIC
  shot.cpp
  status.cpp
)
target_include_directories(inkpass_farm PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(inkpass_farm
  PUBLIC inkpass_core
  PRIVATE inkpass_io nlohmann_json::nlohmann_json inkpass_warnings)
