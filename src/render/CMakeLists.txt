# Assimp's parsers run only in inkpass-import-scene (assimp_import.h); the renderer reads the
# scene it sends back.
add_library(inkpass_assimp_import STATIC
  assimp_import.cpp
  isolated_import.cpp
)
target_include_directories(inkpass_assimp_import PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(inkpass_assimp_import
  PUBLIC inkpass_core
  PRIVATE assimp::assimp inkpass_warnings)
# The helper sits beside inkpass in the build tree; programs elsewhere there (tests, fuzz
# targets) find it through this.
target_compile_definitions(inkpass_assimp_import
  PRIVATE INKPASS_BUILD_HELPER_DIR="${PROJECT_BINARY_DIR}/src/app")

add_executable(inkpass-import-scene import_scene_main.cpp)
target_link_libraries(inkpass-import-scene PRIVATE inkpass_assimp_import inkpass_warnings)
set_target_properties(inkpass-import-scene PROPERTIES
  RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/src/app)

add_library(inkpass_render STATIC
  camera.cpp
  cryptomatte.cpp
  embree_scene.cpp
  renderer.cpp
  scene_loader.cpp
  smooth_normals.cpp
  texture.cpp
)
target_include_directories(inkpass_render PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(inkpass_render
  PUBLIC inkpass_core
  PRIVATE inkpass_assimp_import inkpass_io assimp::assimp embree inkpass_warnings)
# Whatever links the renderer needs the helper at run time.
add_dependencies(inkpass_render inkpass-import-scene)
