// Assimp on untrusted scene files (assimp_import.h): the import that inkpass-import-scene
// runs, and the parent's side that starts it and reads the scene back.

#include "render/assimp_import.h"

#include <assimp/BaseImporter.h>
#include <assimp/commonMetaData.h>
#include <assimp/config.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <assimp/Exporter.hpp>
#include <assimp/Importer.hpp>
#include <cctype>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string_view>

#include "render/isolated_import.h"

namespace inkpass::render {
namespace {

constexpr unsigned kPostProcess = aiProcess_Triangulate | aiProcess_GenSmoothNormals |
                                  aiProcess_JoinIdenticalVertices | aiProcess_SortByPType |
                                  aiProcess_ValidateDataStructure;

// Assimp has ~48 importers, each a parser of untrusted bytes of varying care: 5.2.5's OFF
// reader allocates whatever vertex count a header claims (invalid/OutOfMemory.off: 16 GB and
// 86 s before it fails). inkpass reads the formats design.md names. Not Collada: a few
// hundred mutated .dae files soon make 5.2.5's reader allocate gigabytes.
constexpr std::string_view kFormats[] = {"gltf", "glb", "obj", "ply", "fbx"};

bool imported_as_gltf2(const aiScene& scene) {
  aiString format;
  return scene.mMetaData && scene.mMetaData->Get(AI_METADATA_SOURCE_FORMAT, format) &&
         std::string_view(format.C_Str()) == "glTF2 Importer";
}

// Triangles each glTF primitive declares (its index count / 3; triangle-list primitives
// only, 0 for others), in the order Assimp makes one aiMesh per primitive.
std::vector<size_t> gltf_declared_triangles(const nlohmann::json& doc) {
  std::vector<size_t> out;
  const auto meshes = doc.find("meshes");
  const auto accessors = doc.find("accessors");
  if (meshes == doc.end() || !meshes->is_array()) return out;
  for (const auto& mesh : *meshes) {
    const auto primitives = mesh.find("primitives");
    if (primitives == mesh.end() || !primitives->is_array()) return {};
    for (const auto& prim : *primitives) {
      size_t count = 0;
      const int mode = prim.value("mode", 4);
      const auto indices = prim.find("indices");
      if (mode == 4 && indices != prim.end() && indices->is_number_unsigned() &&
          accessors != doc.end() && accessors->is_array() &&
          indices->get<size_t>() < accessors->size()) {
        count = (*accessors)[indices->get<size_t>()].value("count", size_t(0)) / 3;
      }
      out.push_back(count);
    }
  }
  return out;
}

// Also keeps a misnamed file away from the other parsers: Assimp falls back to trying every
// importer when the one for the extension declines.
void keep_supported_importers(Assimp::Importer& importer) {
  std::vector<Assimp::BaseImporter*> unwanted;
  for (size_t i = 0; i < importer.GetImporterCount(); ++i) {
    std::istringstream extensions(importer.GetImporterInfo(i)->mFileExtensions);
    bool wanted = false;
    for (std::string extension; extensions >> extension;)
      wanted = wanted ||
               std::find(std::begin(kFormats), std::end(kFormats), extension) != std::end(kFormats);
    if (!wanted) unwanted.push_back(importer.GetImporter(i));
  }
  for (Assimp::BaseImporter* loader : unwanted) {
    importer.UnregisterLoader(loader);
    delete loader;  // unregistering hands it back
  }
}

// Whether any mesh has faces of three or more corners (before triangulation).
bool has_surfaces(const aiScene& scene) {
  if (!scene.mMeshes) return false;
  for (unsigned m = 0; m < scene.mNumMeshes; ++m) {
    const aiMesh* mesh = scene.mMeshes[m];
    if (mesh && mesh->mNumFaces > 0 &&
        (mesh->mPrimitiveTypes & (aiPrimitiveType_TRIANGLE | aiPrimitiveType_POLYGON)))
      return true;
  }
  return false;
}

// What Assimp made of the file: imported, checked and post-processed.
struct Imported {
  std::unique_ptr<aiScene> scene;
  bool gltf2 = false;
  std::vector<Diagnostic> warnings;
};

// Assimp on the untrusted file (in inkpass-import-scene only).
Imported import_with_assimp(const std::string& path, bool all_formats) {
  Assimp::Importer importer;
  if (!all_formats) keep_supported_importers(importer);
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE,
                              aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  auto fail_import = [&] {
    const std::string error = importer.GetErrorString();
    fail_malformed(
        path,
        // aiProcess_ValidateDataStructure's words for a face corner past the vertices.
        error.find("::mIndices[") != std::string::npos &&
                error.find("out of range") != std::string::npos
            ? "scene-index"
            : "scene-unreadable",
        "Assimp cannot import it: " + (error.empty() ? std::string("unknown error") : error));
  };
  // Imported raw first: a file of points or lines is "empty" to inkpass, which the
  // post-processing (removing them, then finding nothing left) would report as an error.
  const aiScene* raw = importer.ReadFile(path, 0);
  if (!raw) fail_import();
  if (!has_surfaces(*raw)) {
    fail_malformed(path, "scene-empty",
                   "the file has no triangles (points and lines are not rendered)");
  }
  Imported imported;
  imported.gltf2 = imported_as_gltf2(*raw);
  // Assimp's glTF importer silently drops triangles whose indices point past the vertex
  // arrays (IndexOutOfRange.gltf): compare with what the file declares and say so.
  if (raw->mNumMeshes > 0 && imported.gltf2) {
    if (const auto doc = read_gltf_json(path)) {
      const std::vector<size_t> declared = gltf_declared_triangles(*doc);
      if (declared.size() == raw->mNumMeshes) {
        for (unsigned i = 0; i < raw->mNumMeshes; ++i) {
          const aiMesh& m = *raw->mMeshes[i];
          if (!(m.mPrimitiveTypes & aiPrimitiveType_TRIANGLE) || m.mNumFaces >= declared[i])
            continue;
          imported.warnings.push_back(
              {Severity::warning,
               "scene-index",
               "mesh " + in_quotes(m.mName.C_Str()) + ": " +
                   std::to_string(declared[i] - m.mNumFaces) + " of " +
                   std::to_string(declared[i]) +
                   " triangles use vertex indices out of range and are left out",
               {path},
               {}});
        }
      }
    }
  }
  if (!importer.ApplyPostProcessing(kPostProcess)) fail_import();
  imported.scene.reset(importer.GetOrphanedScene());
  return imported;
}

// Metadata is not needed past the import (gltf2 says what it told), and Assimp 5.2 cannot
// copy every kind of it: its exporter's scene copy asserts on the glTF importer's nested
// "extras" (SceneCombiner.cpp:1353).
void drop_metadata(aiScene& scene) {
  delete scene.mMetaData;
  scene.mMetaData = nullptr;
  std::vector<aiNode*> stack{scene.mRootNode};
  while (!stack.empty()) {
    aiNode* node = stack.back();
    stack.pop_back();
    if (!node) continue;
    delete node->mMetaData;
    node->mMetaData = nullptr;
    stack.insert(stack.end(), node->mChildren, node->mChildren + node->mNumChildren);
  }
}

}  // namespace

const char* const kSceneFormatsHint =
    "inkpass reads glTF 2.0 (.gltf, .glb), OBJ, PLY and FBX; --any-scene-format opens every "
    "format Assimp reads, for files you trust";

bool has_supported_extension(const std::string& path) {
  std::string extension = std::filesystem::path(path).extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return char(std::tolower(c)); });
  return !extension.empty() && std::find(std::begin(kFormats), std::end(kFormats),
                                         extension.substr(1)) != std::end(kFormats);
}

// The JSON of a .gltf, or of a .glb's JSON chunk; nullopt when it cannot be read here.
std::optional<nlohmann::json> read_gltf_json(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  std::string text;
  char header[20] = {};
  in.read(header, sizeof(header));
  if (in.gcount() == sizeof(header) && std::string_view(header, 4) == "glTF") {
    // .glb: 12-byte header, then the JSON chunk (length, type "JSON", bytes).
    uint32_t length = 0, type = 0;
    std::memcpy(&length, header + 12, 4);
    std::memcpy(&type, header + 16, 4);
    std::error_code ec;
    const auto file_size = std::filesystem::file_size(path, ec);
    if (ec || type != 0x4E4F534Au || length > file_size) return std::nullopt;
    text.resize(length);
    in.read(text.data(), std::streamsize(length));
    if (size_t(in.gcount()) != length) return std::nullopt;
  } else {
    in.clear();
    in.seekg(0);
    text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  auto doc = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (!doc.is_object()) return std::nullopt;
  return doc;
}

IsolatedOutput import_for_parent(const std::string& path, bool all_formats) {
  Imported imported = import_with_assimp(path, all_formats);
  drop_metadata(*imported.scene);
  Assimp::Exporter exporter;
  const aiExportDataBlob* blob = exporter.ExportToBlob(imported.scene.get(), "assbin");
  if (!blob) {
    fail_malformed(
        path, "scene-unreadable",
        std::string("Assimp cannot pass the imported scene on: ") + exporter.GetErrorString());
  }
  IsolatedOutput out{std::string(1, imported.gltf2 ? 'g' : '-'), std::move(imported.warnings)};
  out.bytes.append(static_cast<const char*>(blob->data), blob->size);
  return out;
}

ImportedScene import_scene_isolated(const std::string& path, bool all_formats,
                                    double timeout_seconds) {
  std::vector<std::string> command = {helper_executable("inkpass-import-scene"), path};
  if (all_formats) command.push_back("--all-formats");
  IsolatedOutput output = run_isolated(path, "Assimp", command, timeout_seconds);
  // Only the assbin reader, on what our own import process wrote.
  Assimp::Importer importer;
  const aiScene* scene = output.bytes.size() > 1
                             ? importer.ReadFileFromMemory(output.bytes.data() + 1,
                                                           output.bytes.size() - 1, 0, "assbin")
                             : nullptr;
  if (!scene) {
    fail_malformed(path, "scene-unreadable",
                   std::string("cannot read back the scene the import process sent: ") +
                       importer.GetErrorString());
  }
  ImportedScene imported;
  imported.scene.reset(importer.GetOrphanedScene());
  imported.gltf2 = output.bytes[0] == 'g';
  imported.warnings = std::move(output.warnings);
  return imported;
}

}  // namespace inkpass::render
