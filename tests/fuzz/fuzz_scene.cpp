// The scene-loading wrapper over Assimp, for the formats it opens by default (glTF 2.0 as
// .gltf and .glb, OBJ, PLY, FBX): load, evaluate at two times, pick the camera. The first
// byte of the input chooses the extension, the rest is the file. Assimp runs in the loader's
// helper program, inkpass-import-scene (render/assimp_import.h), so its own crashes are a
// Failure here ("scene-import-crashed"): the helper's sanitizer report is printed, and
// fuzzing goes on.

#include "core/diagnostics.h"
#include "render/camera.h"
#include "render/scene_loader.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace inkpass;
  if (size < 1) return 0;
  static const char* const extensions[] = {".gltf", ".glb", ".obj", ".ply", ".fbx"};
  const std::string path =
      fuzz::input_file(std::string("scene") + extensions[data[0] % 5], data + 1, size - 1);
  render::LoadOptions options;
  options.max_triangles = 1'000'000;
  options.max_texture_pixels = size_t(2048) * 2048;
  options.import_timeout_seconds = 8;  // under libFuzzer's -timeout=20 (scripts/fuzz.sh)
  try {
    const render::SceneFile file = render::SceneFile::load(path, options);
    for (double seconds : {0.0, file.animation_duration()}) {
      const render::Scene scene = file.evaluate(seconds);
      if (!scene.meshes.empty()) (void)render::choose_camera(scene, 4.0f / 3.0f, {});
    }
  } catch (const Failure& f) {
    if (f.exit_code() != ExitCode::malformed_input && f.exit_code() != ExitCode::usage)
      __builtin_trap();
  }
  return 0;
}
