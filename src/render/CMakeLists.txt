add_library(inkpass_render STATIC
  camera.cpp
  cryptomatte.cpp
  embree_scene.cpp
  renderer.cpp
  isolated_import.cpp
  scene_loader.cpp
  texture.cpp
)
target_include_directories(inkpass_render PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(inkpass_render
  PUBLIC inkpass_core
  PRIVATE inkpass_io assimp::assimp embree inkpass_warnings)
