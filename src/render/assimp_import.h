#pragma once
// Assimp's parsers on untrusted scene files, kept out of inkpass's own process. Assimp 5.2 is
// Debian's and cannot be patched here, and fuzzing found mutated PLY and OBJ files on which
// it frees a pointer it never allocated (issue 18): so a separate program,
// inkpass-import-scene, imports, checks and post-processes the file, and sends the scene back
// in Assimp's own binary dump format (assbin). A crash there is an error naming the file.

#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/diagnostics.h"
#include "render/isolated_import.h"

struct aiScene;

namespace inkpass::render {

// What the formats inkpass reads by default are, for messages.
extern const char* const kSceneFormatsHint;
// Whether the extension is one of glTF (.gltf, .glb), OBJ, PLY and FBX, in any case.
bool has_supported_extension(const std::string& path);

// The JSON of a .gltf, or of a .glb's JSON chunk; nullopt when it cannot be read.
std::optional<nlohmann::json> read_gltf_json(const std::string& path);

inline std::string in_quotes(const std::string& name) {
  return "'" + name + "'";
}

struct ImportedScene {
  std::unique_ptr<aiScene> scene;  // post-processed: triangulated, smooth normals, validated
  bool gltf2 = false;              // read by the glTF 2.0 importer (its quirks apply)
  std::vector<Diagnostic> warnings;
};

// Runs inkpass-import-scene on `path` and reads back what it sends. Throws the import's own
// Failure (scene-unreadable, scene-index, scene-empty, ...), or scene-import-crashed.
// `all_formats`: every format Assimp reads, else only the four above. `timeout_seconds`: as
// run_isolated's (scene-import-timeout past it; 0 waits as long as it runs).
ImportedScene import_scene_isolated(const std::string& path, bool all_formats,
                                    double timeout_seconds);

// inkpass-import-scene's work: the import and its assbin dump, prefixed by 'g' for glTF 2.0
// files and '-' for others.
IsolatedOutput import_for_parent(const std::string& path, bool all_formats);

}  // namespace inkpass::render
