#pragma once
// Scene files through Assimp 5.2: glTF 2.0 (.gltf/.glb) first-class, OBJ+MTL, PLY and FBX (by
// extension; Assimp's other parsers stay off: untrusted input). A SceneFile
// holds the imported file and evaluates it at any time (node and camera animations of the
// first animation), so a frame range imports once.

#include <memory>
#include <string>

#include "render/scene.h"

namespace inkpass::render {

struct LoadOptions {
  // Refuse files beyond these before building anything big (untrusted input).
  size_t max_triangles = 50'000'000;
  size_t max_texture_pixels = size_t(16384) * 16384;
  // Off: only glTF, OBJ, PLY and FBX, whose Assimp readers survived fuzzing here. On: every
  // format Assimp 5.2 reads (Collada, 3DS, OFF, ...), for files you trust: some of those
  // readers believe the counts in a file's header (invalid/OutOfMemory.off took 86 s and 16 GB).
  bool all_formats = false;
  // Wall seconds the import process may run before it is killed (scene-import-timeout):
  // Assimp 5.2's PLY reader loops forever on some damaged files. 0: no limit. Ten minutes
  // is far past what Assimp needs for any asset that fits the triangle limit.
  double import_timeout_seconds = 600;
  // >= 0: every mesh's normals recomputed from its faces, smoothed across edges whose faces
  // meet within this many degrees (smooth_normals.h); < 0: the file's (or Assimp's, where
  // the file has none).
  float smooth_normals_degrees = -1;
};

class SceneFile {
 public:
  // Imports and validates. Throws Failure (ExitCode::malformed_input) naming the file (and
  // the mesh or node) for anything malformed: unreadable, empty scene, out-of-range
  // indices, NaN/Inf positions or transforms, too many triangles.
  static SceneFile load(const std::string& path, const LoadOptions& options = {});

  const std::string& path() const;
  // Length of the longest animation, in seconds; 0 when the file has none.
  double animation_duration() const;
  // The scene at `seconds` from the animation start (clamped to the animation's range; NaN
  // is 0). Throws Failure (malformed_input, "scene-nan") when the animated transforms
  // overflow to non-finite positions.
  Scene evaluate(double seconds) const;

  struct Impl;

 private:
  std::shared_ptr<const Impl> impl_;
};

}  // namespace inkpass::render
