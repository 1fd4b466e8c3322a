// Scene files through Assimp 5.2.5 (Debian 12) into render::Scene. The importer's scene is kept
// and re-walked for every evaluate(t), so a frame range imports once.
//
// Quirks of that version handled here (checked in its source and by scene_loader_test.cpp):
//  - glTF cameras: mHorizontalFOV is yfov * aspectRatio (yfov alone when the file gives no
//    ratio), a missing zfar reads as 100, and mPosition repeats the camera node's own
//    translation (assimp PR #2986, reverted after 5.2 by #5055) that the node already applies.
//  - Other formats: mHorizontalFOV is the FULL horizontal angle (the FBX importer copies
//    FieldOfView, the Collada one xfov: 49.13 degrees in models/Collada/cameras.dae reads as
//    0.8576), although camera.h documents the half angle.
//  - Lights: the intensity is multiplied into the colours. glTF spot cones arrive as
//    KHR_lights_punctual's half angles; the FBX importer copies FBX's full cone angles.
//  - UVs: the glTF importer flips v (v = 1 - v_gltf), so every format arrives with v = 0 at
//    the bottom of the image (OpenGL's convention); aiProcess_FlipUVs would undo that only for
//    glTF.
//  - Out-of-range indices: the glTF importer silently drops such triangles (the file fails only
//    when no triangle is left); elsewhere aiProcess_ValidateDataStructure rejects them.
//  - mTicksPerSecond 0 means 25 ticks per second, as Assimp's own viewer plays it.
//  - Assimp leaves NaN and Inf in place (only aiProcess_FindInvalidData would "repair" them,
//    silently): they are checked here and rejected.
//  - Some readers trust the counts in a file's header (OFF, PLY): only glTF, OBJ, PLY and FBX
//    are enabled, and a PLY header is checked against the file size first.
//  - Some mutated PLY and OBJ files make it free a pointer it never allocated: it runs in a
//    helper program, inkpass-import-scene (assimp_import.h), which sends the scene back as assbin.

#include "render/scene_loader.h"

#include <assimp/scene.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string_view>
#include <unordered_map>

#include "core/text.h"
#include "io/image_io.h"
#include "render/assimp_import.h"
#include "render/smooth_normals.h"

namespace inkpass::render {
namespace {

constexpr double kPi = 3.14159265358979323846;

Mat4 to_mat4(const aiMatrix4x4& a) {
  Mat4 r;
  for (unsigned i = 0; i < 4; ++i)
    for (unsigned j = 0; j < 4; ++j) r.m[i][j] = a[i][j];
  return r;
}

Vec3 to_vec3(const aiVector3D& v) {
  return {v.x, v.y, v.z};
}

bool is_finite(const Mat4& m) {
  for (const auto& row : m.m)
    for (float f : row)
      if (!std::isfinite(f)) return false;
  return true;
}

bool within_scene_range(const Vec3& p) {
  return std::fabs(p.x) <= kMaxSceneCoordinate && std::fabs(p.y) <= kMaxSceneCoordinate &&
         std::fabs(p.z) <= kMaxSceneCoordinate;
}
constexpr const char* kOutOfRange =
    "beyond the +-1e12 that the renderer resolves (check the file's units and transforms)";

bool is_finite(const aiVector3D& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

std::string describe(Vec3 v) {
  char text[96];
  std::snprintf(text, sizeof(text), "(%g, %g, %g)", double(v.x), double(v.y), double(v.z));
  return text;
}

std::string mesh_label(const aiMesh& mesh, unsigned index) {
  return mesh.mName.length > 0 ? mesh.mName.C_Str() : "mesh " + std::to_string(index);
}

// Transforms normals as the inverse-transpose of m's upper 3x3 does, up to a positive factor
// (normals are renormalised): the cofactor matrix, signed by the determinant. Unlike the
// inverse it exists for singular transforms (an object scaled flat).
struct NormalTransform {
  Vec3 x, y, z;  // images of the unit axes
  Vec3 apply(Vec3 n) const { return x * n.x + y * n.y + z * n.z; }
};

NormalTransform normal_transform(const Mat4& m) {
  const Vec3 a{m.m[0][0], m.m[1][0], m.m[2][0]};
  const Vec3 b{m.m[0][1], m.m[1][1], m.m[2][1]};
  const Vec3 c{m.m[0][2], m.m[1][2], m.m[2][2]};
  const float sign = dot(a, cross(b, c)) < 0 ? -1.0f : 1.0f;
  return {cross(b, c) * sign, cross(c, a) * sign, cross(a, b) * sign};
}

// The rigid part of a transform (Gram-Schmidt on its axes): a scaled camera node must not
// distort the view.
Mat4 rigid(const Mat4& m) {
  Vec3 x = normalize({m.m[0][0], m.m[1][0], m.m[2][0]});
  Vec3 y{m.m[0][1], m.m[1][1], m.m[2][1]};
  y = normalize(y - x * dot(x, y));
  if (length(x) == 0 || length(y) == 0) {
    x = {1, 0, 0};
    y = {0, 1, 0};
  }
  const Vec3 z = cross(x, y);
  Mat4 r = m;
  for (int i = 0; i < 3; ++i) {
    r.m[i][0] = x[i];
    r.m[i][1] = y[i];
    r.m[i][2] = z[i];
    r.m[3][i] = 0;
  }
  r.m[3][3] = 1;
  return r;
}

// Which glTF camera nodes state a zfar, keyed by the node name Assimp gives their camera (the
// node's name, else "nodes[i]"); nullopt when the JSON cannot be read here. Assimp reports a
// missing zfar as 100, indistinguishable from a stated 100 without this.
std::optional<std::unordered_map<std::string, bool>> gltf_camera_nodes_with_zfar(
    const std::string& path) {
  const std::optional<nlohmann::json> parsed = read_gltf_json(path);
  if (!parsed) return std::nullopt;
  const nlohmann::json& doc = *parsed;
  const auto nodes = doc.find("nodes");
  const auto cameras = doc.find("cameras");
  if (nodes == doc.end() || cameras == doc.end() || !nodes->is_array() || !cameras->is_array())
    return std::nullopt;
  std::unordered_map<std::string, bool> has_zfar;
  for (size_t i = 0; i < nodes->size(); ++i) {
    const auto& node = (*nodes)[i];
    if (!node.is_object()) continue;
    const auto camera = node.find("camera");
    if (camera == node.end() || !camera->is_number_unsigned()) continue;
    const auto index = camera->get<size_t>();
    if (index >= cameras->size() || !(*cameras)[index].is_object()) continue;
    const auto& cam = (*cameras)[index];
    const auto type = cam.find("type");
    const bool ortho = type != cam.end() && type->is_string() && *type == "orthographic";
    const auto params = cam.find(ortho ? "orthographic" : "perspective");
    const bool zfar = params != cam.end() && params->is_object() && params->contains("zfar");
    const auto name = node.find("name");
    std::string key = name != node.end() && name->is_string() ? name->get<std::string>() : "";
    if (key.empty()) key = "nodes[" + std::to_string(i) + "]";
    has_zfar.emplace(key, zfar);
  }
  return has_zfar;
}

// Key interpolation, clamped to the keys' range. The index is clamped too: Assimp only warns
// about keys out of time order, and the binary search must stay inside the array.
template <class Key>
std::pair<const Key*, double> bracket(const Key* keys, unsigned count, double ticks) {
  const Key* next = std::upper_bound(
      keys, keys + count, ticks, [](double t, const Key& key) { return t < double(key.mTime); });
  next = std::clamp(next, keys + 1, keys + count - 1);
  const Key* prev = next - 1;
  const double span = next->mTime - prev->mTime;
  return {prev, span > 0 ? std::clamp((ticks - prev->mTime) / span, 0.0, 1.0) : 0.0};
}

aiVector3D sample(const aiVectorKey* keys, unsigned count, double ticks) {
  if (count == 1 || ticks <= keys[0].mTime) return keys[0].mValue;
  if (ticks >= keys[count - 1].mTime) return keys[count - 1].mValue;
  const auto [prev, f] = bracket(keys, count, ticks);
  return prev->mValue + (prev[1].mValue - prev->mValue) * float(f);
}

aiQuaternion sample(const aiQuatKey* keys, unsigned count, double ticks) {
  if (count == 1 || ticks <= keys[0].mTime) return keys[0].mValue;
  if (ticks >= keys[count - 1].mTime) return keys[count - 1].mValue;
  const auto [prev, f] = bracket(keys, count, ticks);
  aiQuaternion out;
  aiQuaternion::Interpolate(out, prev->mValue, prev[1].mValue, float(f));
  return out.Normalize();
}

// A channel replaces the node's whole local transform; the parts it has no keys for keep the
// node's own values.
Mat4 animated_local(const aiNodeAnim& channel, const aiMatrix4x4& rest, double ticks) {
  aiVector3D scaling(1, 1, 1), position;
  aiQuaternion rotation;
  if (channel.mNumPositionKeys == 0 || channel.mNumRotationKeys == 0 ||
      channel.mNumScalingKeys == 0) {
    rest.Decompose(scaling, rotation, position);
    // A node scaled to nothing has no rotation to recover.
    if (!std::isfinite(rotation.w + rotation.x + rotation.y + rotation.z)) rotation = {};
  }
  if (channel.mNumPositionKeys > 0)
    position = sample(channel.mPositionKeys, channel.mNumPositionKeys, ticks);
  if (channel.mNumRotationKeys > 0)
    rotation = sample(channel.mRotationKeys, channel.mNumRotationKeys, ticks);
  if (channel.mNumScalingKeys > 0)
    scaling = sample(channel.mScalingKeys, channel.mNumScalingKeys, ticks);
  return to_mat4(aiMatrix4x4(scaling, rotation, position));
}

Texture to_texture(const Image& image, std::string name) {
  Texture texture;
  texture.name = std::move(name);
  texture.width = image.width();
  texture.height = image.height();
  texture.rgba.assign(size_t(image.width()) * size_t(image.height()) * 4, 1.0f);
  const Plane* grey = image.find("Y");
  if (!grey && !image.channels().empty()) grey = &image.channels().front().plane;
  const Plane* r = image.find("R") ? image.find("R") : grey;
  const Plane* g = image.find("G") ? image.find("G") : grey;
  const Plane* b = image.find("B") ? image.find("B") : grey;
  const Plane* a = image.find("A");
  for (int y = 0; y < image.height(); ++y) {
    float* out = &texture.rgba[size_t(y) * size_t(image.width()) * 4];
    for (int x = 0; x < image.width(); ++x, out += 4) {
      const float alpha = a ? a->at(x, y) : 1.0f;
      // io premultiplies; a Texture holds straight colour (alpha 0 leaves black).
      const float unpremultiply = alpha > 0 ? 1.0f / alpha : 1.0f;
      out[0] = r->at(x, y) * unpremultiply;
      out[1] = g->at(x, y) * unpremultiply;
      out[2] = b->at(x, y) * unpremultiply;
      out[3] = alpha;
    }
  }
  return texture;
}

// `name` in `folder`, or the entry whose name equals it but for letter case (a scene made on
// Windows or macOS names "Wood.JPG" for wood.jpg); empty when there is neither.
std::filesystem::path entry_in(const std::filesystem::path& folder, const std::string& name) {
  std::error_code ec;
  if (std::filesystem::exists(folder / name, ec)) return folder / name;
  const std::string wanted = to_lower(name);
  for (std::filesystem::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec))
    if (to_lower(it->path().filename().string()) == wanted) return it->path();
  return {};
}

// A texture file as a scene names it, the way Blender's importers look for it: the path as
// written (relative to the scene's folder); else, beside the scene, the path without its
// drive or root and then without each leading folder in turn ("D:\\proj\\tex\\wood.jpg":
// proj/tex/wood.jpg, tex/wood.jpg, wood.jpg: the author's machine had other folders). '\\'
// is read as '/', and each part matches regardless of letter case when it is not there as
// written. `guessed` says the file was found other than as written. The path as written
// when nothing matches (the read then says why).
std::string find_texture_file(const std::filesystem::path& folder, const std::string& reference,
                              bool& guessed) {
  namespace fs = std::filesystem;
  std::string relative = reference;
  std::replace(relative.begin(), relative.end(), '\\', '/');
  const fs::path written =
      fs::path(relative).is_relative() ? folder / relative : fs::path(relative);
  std::error_code ec;
  guessed = false;
  if (fs::exists(written, ec)) return written.lexically_normal().string();
  std::vector<fs::path> parts;
  for (const fs::path& part : fs::path(relative).relative_path()) {
    const std::string text = part.string();
    if (parts.empty() && text.size() == 2 && text[1] == ':') continue;  // a drive, "D:"
    if (text != "." && !text.empty()) parts.push_back(part);
  }
  for (size_t first = 0; first < parts.size(); ++first) {
    fs::path at = folder;
    for (size_t k = first; k < parts.size() && !at.empty(); ++k)
      at = parts[k] == ".." ? at / parts[k] : entry_in(at, parts[k].string());
    if (!at.empty() && fs::is_regular_file(at, ec)) {
      guessed = true;
      return at.lexically_normal().string();
    }
  }
  return written.lexically_normal().string();
}

// Decodes each texture once; a texture that cannot be used becomes a warning, not a failure.
class TextureLoader {
 public:
  TextureLoader(const aiScene& scene, const std::string& scene_path, const LoadOptions& options,
                std::vector<Texture>& textures, std::vector<Diagnostic>& warnings)
      : scene_(scene),
        scene_path_(scene_path),
        options_(options),
        textures_(textures),
        warnings_(warnings) {}

  int load(const std::string& reference, const std::string& material) {
    if (auto it = loaded_.find(reference); it != loaded_.end()) return it->second;
    int index = -1;
    try {
      textures_.push_back(decode(reference, material));
      index = int(textures_.size()) - 1;
    } catch (const Failure& failure) {
      warnings_.push_back(
          {Severity::warning,
           "texture-missing",
           "texture " + in_quotes(reference) + " of material " + in_quotes(material) +
               " cannot be used: " + failure.diagnostic().message + " (" +
               failure.diagnostic().where.file + "); rendering with the base colour only",
           {scene_path_},
           {}});
    }
    loaded_.emplace(reference, index);
    return index;
  }

 private:
  Texture decode(const std::string& reference, const std::string& material) {
    io::ReadOptions read;
    read.texture_formats = true;
    // Before decoding: up to 4 float channels of max_texture_pixels.
    constexpr size_t kTexelBytes = 4 * sizeof(float);
    read.limits.max_bytes =
        std::min(options_.max_texture_pixels, SIZE_MAX / kTexelBytes) * kTexelBytes;
    std::string name;
    Image image;
    if (const auto [embedded, index] = scene_.GetEmbeddedTextureAndIndex(reference.c_str());
        embedded) {
      name = scene_path_ + "#embedded " + std::to_string(index);
      if (embedded->mHeight != 0) {
        fail_malformed(name, "texture-format", "uncompressed embedded textures are not supported");
      }
      image = io::read_image_from_memory(embedded->pcData, embedded->mWidth, name, read);
    } else {
      const std::filesystem::path folder = std::filesystem::path(scene_path_).parent_path();
      bool guessed = false;
      name = find_texture_file(folder, reference, guessed);
      if (guessed)
        warnings_.push_back({Severity::warning,
                             "texture-path",
                             "texture " + in_quotes(reference) + " of material " +
                                 in_quotes(material) + " is not where the file says: using " +
                                 in_quotes(name),
                             {scene_path_},
                             {}});
      image = io::read_image(name, read);
    }
    const size_t pixels = size_t(image.width()) * size_t(image.height());
    if (pixels > options_.max_texture_pixels) {
      fail_malformed(name, "texture-too-large",
                     std::to_string(image.width()) + "x" + std::to_string(image.height()) +
                         " pixels, over the limit of " +
                         std::to_string(options_.max_texture_pixels));
    }
    return to_texture(image, name);
  }

  const aiScene& scene_;
  const std::string& scene_path_;
  const LoadOptions& options_;
  std::vector<Texture>& textures_;
  std::vector<Diagnostic>& warnings_;
  std::map<std::string, int> loaded_;  // reference -> index into textures_, -1: unusable
};

// Bytes of a PLY scalar type; 0 for a name that is none.
size_t ply_type_size(const std::string& type) {
  static const std::unordered_map<std::string, size_t> sizes = {
      {"char", 1},  {"uchar", 1},   {"int8", 1},   {"uint8", 1},  {"short", 2}, {"ushort", 2},
      {"int16", 2}, {"uint16", 2},  {"int", 4},    {"uint", 4},   {"int32", 4}, {"uint32", 4},
      {"float", 4}, {"float32", 4}, {"double", 8}, {"float64", 8}};
  const auto it = sizes.find(type);
  return it == sizes.end() ? 0 : it->second;
}

// Assimp 5.2.5's PLY reader trusts its header: element counts size its arrays (a few bytes
// claiming a billion vertices run for minutes through gigabytes) and a damaged header line
// can make it loop forever or crash. So the header is checked here first: its grammar, and
// counts the file can hold (a value takes at least 2 bytes in ASCII: a digit, a separator).
// A binary glTF (GLB, by its magic) whose chunk lengths run past the end of the file: Assimp
// 5.2 allocates a chunk's declared length before reading it, so a 1.8 KB file declaring a
// 4 GB JSON chunk took 4 GB and 10 s to be refused (found by fuzz_scene). Only lengths past
// the file are refused: the header's own total length is off by a few bytes in files Assimp
// reads (assimp-testmodels' glTF 1 BoxTextured.glb).
void check_glb_header(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  unsigned char header[20];
  if (!in.read(reinterpret_cast<char*>(header), 12) || std::memcmp(header, "glTF", 4) != 0) return;
  auto u32 = [](const unsigned char* b) {
    return uint32_t(b[0]) | uint32_t(b[1]) << 8 | uint32_t(b[2]) << 16 | uint32_t(b[3]) << 24;
  };
  std::error_code ec;
  const uint64_t file_size = std::filesystem::file_size(path, ec);
  if (ec) return;  // Assimp says what is wrong
  auto too_long = [&](const std::string& what, uint64_t at, uint64_t declared) {
    fail_malformed(path, "scene-unreadable",
                   "malformed GLB: " + what + " at byte " + std::to_string(at) + " declares " +
                       std::to_string(declared) + " bytes; " +
                       std::to_string(file_size - std::min(file_size, at + 8)) + " are left");
  };
  if (u32(header + 4) == 1) {  // glTF 1: one content block after a 20-byte header
    if (in.read(reinterpret_cast<char*>(header + 12), 8) &&
        20 + uint64_t(u32(header + 12)) > file_size)
      too_long("the content", 12, u32(header + 12));
    return;
  }
  uint64_t at = 12;  // glTF 2: chunks of (length, type, data)
  for (int chunk = 0; at + 8 <= file_size; ++chunk) {
    unsigned char chunk_header[8];
    in.seekg(std::streamoff(at));
    if (!in.read(reinterpret_cast<char*>(chunk_header), 8)) break;
    const uint64_t chunk_length = u32(chunk_header);
    if (at + 8 + chunk_length > file_size)
      too_long("chunk " + std::to_string(chunk), at, chunk_length);
    at += 8 + chunk_length;
  }
}

void check_ply_header(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  if (!std::getline(in, line) || line.rfind("ply", 0) != 0) return;  // Assimp says what is wrong
  auto bad = [&](const std::string& why) {
    fail_malformed(path, "scene-unreadable", "malformed PLY header: " + why);
  };
  struct Element {
    std::string name;
    uint64_t count = 0;
    uint64_t min_bytes = 0;  // per element
  };
  std::vector<Element> elements;
  std::string format;
  for (int number = 2; number < 100000 && std::getline(in, line); ++number) {
    std::istringstream words(line);
    std::string keyword, type, name, rest;
    words >> keyword;
    const std::string where = "line " + std::to_string(number);
    if (keyword == "format") {
      words >> format >> rest;
      if (format != "ascii" && format != "binary_little_endian" && format != "binary_big_endian")
        bad(where + ": unknown format '" + format + "'");
    } else if (keyword == "element") {
      std::string count;
      words >> name >> count;
      if (name.empty() || count.empty() || count.size() > 19 ||
          count.find_first_not_of("0123456789") != std::string::npos)
        bad(where + ": expected 'element <name> <count>'");
      elements.push_back({name, std::stoull(count), 0});
    } else if (keyword == "property") {
      if (elements.empty()) bad(where + ": a property before any element");
      words >> type;
      size_t bytes = ply_type_size(type);
      if (type == "list") {
        std::string item;
        words >> type >> item;
        bytes = ply_type_size(type);  // the count's: a list may be empty
        if (ply_type_size(item) == 0) bytes = 0;
      }
      words >> name;
      if (bytes == 0 || name.empty())
        bad(where + ": expected 'property [list <type>] <type> <name>'");
      elements.back().min_bytes += format == "ascii" ? 2 : bytes;
    } else if (keyword == "end_header") {
      if (format.empty()) bad("no format line");
      std::error_code ec;
      const auto size = std::filesystem::file_size(path, ec);
      const auto header = in.tellg();
      if (ec || header < 0) return;
      uint64_t left = size - uint64_t(header) + 1;  // the last line may lack its newline
      for (const auto& e : elements) {
        // An element without properties still costs Assimp a record: at least a byte, then.
        const uint64_t min_bytes = std::max<uint64_t>(e.min_bytes, 1);
        if (e.count > left / min_bytes) {
          fail_malformed(path, "scene-truncated",
                         "the header declares " + std::to_string(e.count) + " '" + e.name +
                             "' elements, more than the file's " + std::to_string(size) +
                             " bytes can hold");
        }
        left -= e.count * min_bytes;
      }
      return;
    }
    // Other lines are skipped, as Assimp does (Blender 2.47 wrote a comment without "comment").
  }
  bad("no end_header");
}

}  // namespace

struct SceneFile::Impl {
  struct Node {
    const aiNode* node = nullptr;
    int parent = -1;                      // index into nodes, -1: the root
    const aiNodeAnim* channel = nullptr;  // its channel in the first animation
  };
  struct CameraSource {
    Camera camera;  // camera_to_world still in the node's space
    int node = -1;  // -1: none, the camera is in world space
  };
  struct LightSource {
    Light light;  // position and direction still in the node's space
    int node = -1;
  };

  std::string path;
  std::unique_ptr<aiScene> scene;
  std::vector<Node> nodes;  // depth first, parents before children
  // The first node of each name in that order, as aiNode::FindNode finds it: animation
  // channels, cameras and lights name their node.
  std::unordered_map<std::string_view, int> node_by_name;
  std::vector<Material> materials;
  // Decoded once, while loading; every evaluation's Scene shares them.
  std::shared_ptr<std::vector<Texture>> textures = std::make_shared<std::vector<Texture>>();
  std::vector<CameraSource> cameras;
  std::vector<LightSource> lights;
  bool gltf2 = false;  // read by the glTF 2.0 importer (its quirks apply)
  std::vector<Diagnostic> warnings;
  double duration_seconds = 0;
  double ticks_per_second = 25;  // of the first animation
  // Per aiMesh, when --smooth-normals recomputed its normals (in the mesh's own space).
  std::vector<std::optional<SmoothedNormals>> smoothed;

  int find_node(const aiString& name) const {
    const auto it = node_by_name.find(name.C_Str());
    return it == node_by_name.end() ? -1 : it->second;
  }
  [[noreturn]] void fail(std::string code, std::string message) const {
    fail_malformed(path, std::move(code), std::move(message));
  }
  void flatten_nodes();
  void bind_animation();
  void check_meshes();
  void smooth_mesh_normals(float crease_degrees);
  void load_materials(const LoadOptions& options);
  void load_cameras();
  void load_lights();
};

void SceneFile::Impl::flatten_nodes() {
  // An explicit stack: Assimp's hierarchies can be deeper than the call stack allows.
  std::vector<std::pair<const aiNode*, int>> stack{{scene->mRootNode, -1}};
  while (!stack.empty()) {
    const auto [node, parent] = stack.back();
    stack.pop_back();
    const int index = int(nodes.size());
    nodes.push_back({node, parent, nullptr});
    node_by_name.emplace(node->mName.C_Str(), index);
    if (!is_finite(to_mat4(node->mTransformation))) {
      fail("scene-nan", "node " + in_quotes(node->mName.C_Str()) + " has a non-finite transform");
    }
    for (unsigned c = node->mNumChildren; c-- > 0;) stack.emplace_back(node->mChildren[c], index);
  }
}

void SceneFile::Impl::bind_animation() {
  for (unsigned a = 0; a < scene->mNumAnimations; ++a) {
    const aiAnimation& animation = *scene->mAnimations[a];
    const double tps = animation.mTicksPerSecond > 0 ? animation.mTicksPerSecond : 25.0;
    const double seconds = animation.mDuration / tps;
    if (std::isfinite(seconds)) duration_seconds = std::max(duration_seconds, seconds);
    if (a == 0) ticks_per_second = tps;
  }
  if (scene->mNumAnimations == 0) return;
  const aiAnimation& first = *scene->mAnimations[0];
  for (unsigned c = 0; c < first.mNumChannels; ++c) {
    const aiNodeAnim& channel = *first.mChannels[c];
    const std::string node_name = channel.mNodeName.C_Str();
    auto bad = [&] {
      fail("scene-nan", "the animation of node " + in_quotes(node_name) + " has non-finite keys");
    };
    for (unsigned k = 0; k < channel.mNumPositionKeys; ++k)
      if (!is_finite(channel.mPositionKeys[k].mValue) ||
          !std::isfinite(channel.mPositionKeys[k].mTime))
        bad();
    for (unsigned k = 0; k < channel.mNumScalingKeys; ++k)
      if (!is_finite(channel.mScalingKeys[k].mValue) ||
          !std::isfinite(channel.mScalingKeys[k].mTime))
        bad();
    for (unsigned k = 0; k < channel.mNumRotationKeys; ++k) {
      const aiQuaternion& q = channel.mRotationKeys[k].mValue;
      if (!std::isfinite(q.w) || !std::isfinite(q.x) || !std::isfinite(q.y) ||
          !std::isfinite(q.z) || !std::isfinite(channel.mRotationKeys[k].mTime))
        bad();
    }
    if (const int node = find_node(channel.mNodeName); node >= 0)
      nodes[size_t(node)].channel = &channel;
  }
}

void SceneFile::Impl::check_meshes() {
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    aiMesh& mesh = *scene->mMeshes[m];
    if (!(mesh.mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;
    const std::string label = in_quotes(mesh_label(mesh, m));
    if (!mesh.HasNormals()) fail("scene-unreadable", "mesh " + label + " has no normals");
    auto bad = [&](unsigned v, const char* what, Vec3 value) {
      fail("scene-nan", "mesh " + label + ": vertex " + std::to_string(v) + " has a non-finite " +
                            what + " " + describe(value));
    };
    // Positions first: normals generated from a bad position are bad too.
    for (unsigned v = 0; v < mesh.mNumVertices; ++v)
      if (!is_finite(mesh.mVertices[v])) bad(v, "position", to_vec3(mesh.mVertices[v]));
    const aiVector3D* uvs = mesh.mTextureCoords[0];
    for (unsigned v = 0; v < mesh.mNumVertices; ++v) {
      if (!is_finite(mesh.mNormals[v])) bad(v, "normal", to_vec3(mesh.mNormals[v]));
      if (uvs && !(std::isfinite(uvs[v].x) && std::isfinite(uvs[v].y)))
        bad(v, "texture coordinate", to_vec3(uvs[v]));
    }
    for (unsigned f = 0; f < mesh.mNumFaces; ++f) {
      const aiFace& face = mesh.mFaces[f];
      for (unsigned i = 0; i < face.mNumIndices; ++i)
        if (face.mIndices[i] >= mesh.mNumVertices)
          fail("scene-index", "mesh " + label + ": triangle " + std::to_string(f) +
                                  " refers to vertex " + std::to_string(face.mIndices[i]) + " of " +
                                  std::to_string(mesh.mNumVertices));
    }
    // Zero-length normals (BoxBadNormals.glb has them) would leave hull shells unextruded and
    // shading undefined: the faces around such a vertex give it one.
    std::vector<Vec3> face_sum;
    size_t repaired = 0;
    for (unsigned v = 0; v < mesh.mNumVertices; ++v) {
      if (length(to_vec3(mesh.mNormals[v])) > 0) continue;
      if (face_sum.empty()) {
        face_sum.assign(mesh.mNumVertices, Vec3{});
        for (unsigned f = 0; f < mesh.mNumFaces; ++f) {
          const aiFace& face = mesh.mFaces[f];
          if (face.mNumIndices != 3) continue;
          const Vec3 p0 = to_vec3(mesh.mVertices[face.mIndices[0]]);
          const Vec3 area = cross(to_vec3(mesh.mVertices[face.mIndices[1]]) - p0,
                                  to_vec3(mesh.mVertices[face.mIndices[2]]) - p0);
          for (unsigned i = 0; i < 3; ++i) face_sum[face.mIndices[i]] += area;
        }
      }
      Vec3 n = normalize(face_sum[v]);
      if (length(n) == 0) n = {0, 0, 1};  // only degenerate triangles use it: never hit
      mesh.mNormals[v] = aiVector3D(n.x, n.y, n.z);
      ++repaired;
    }
    if (repaired > 0) {
      warnings.push_back({Severity::warning,
                          "mesh-normals",
                          "mesh " + label + ": " + std::to_string(repaired) +
                              " normals have zero length; using the faces' normals there",
                          {path},
                          {}});
    }
  }
}

void SceneFile::Impl::smooth_mesh_normals(float crease_degrees) {
  smoothed.resize(scene->mNumMeshes);
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh& mesh = *scene->mMeshes[m];
    if (!(mesh.mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;
    std::vector<Vec3> positions(mesh.mNumVertices), normals(mesh.mNumVertices);
    for (unsigned v = 0; v < mesh.mNumVertices; ++v) {
      positions[v] = to_vec3(mesh.mVertices[v]);
      normals[v] = to_vec3(mesh.mNormals[v]);
    }
    std::vector<uint32_t> indices;
    indices.reserve(size_t(mesh.mNumFaces) * 3);
    for (unsigned f = 0; f < mesh.mNumFaces; ++f)
      if (mesh.mFaces[f].mNumIndices == 3)
        indices.insert(indices.end(), mesh.mFaces[f].mIndices, mesh.mFaces[f].mIndices + 3);
    smoothed[m] = smooth_normals(positions, normals, indices, crease_degrees);
  }
}

void SceneFile::Impl::load_materials(const LoadOptions& options) {
  materials.push_back({"default", {0.8f, 0.8f, 0.8f}, -1});
  TextureLoader loader(*scene, path, options, *textures, warnings);
  for (unsigned i = 0; i < scene->mNumMaterials; ++i) {
    const aiMaterial& source = *scene->mMaterials[i];
    Material material;
    material.name = source.GetName().C_Str();
    aiColor4D base;
    aiColor3D diffuse;
    if (source.Get(AI_MATKEY_BASE_COLOR, base) == AI_SUCCESS) {
      material.base_color = {base.r, base.g, base.b};
    } else if (source.Get(AI_MATKEY_COLOR_DIFFUSE, diffuse) == AI_SUCCESS) {
      material.base_color = {diffuse.r, diffuse.g, diffuse.b};
    }
    if (!is_finite(material.base_color)) {
      fail("scene-nan", "material " + in_quotes(material.name) + " has a non-finite colour " +
                            describe(material.base_color));
    }
    const aiTextureType type = source.GetTextureCount(aiTextureType_BASE_COLOR) > 0
                                   ? aiTextureType_BASE_COLOR
                                   : aiTextureType_DIFFUSE;
    aiString reference;
    if (source.GetTexture(type, 0, &reference) == AI_SUCCESS && reference.length > 0) {
      material.base_color_texture = loader.load(reference.C_Str(), material.name);
    }
    materials.push_back(std::move(material));
  }
}

void SceneFile::Impl::load_cameras() {
  const bool gltf = gltf2;
  std::optional<std::unordered_map<std::string, bool>> zfar_stated;
  if (gltf) {
    for (unsigned i = 0; i < scene->mNumCameras; ++i)
      if (scene->mCameras[i]->mClipPlaneFar == 100.0f) {
        zfar_stated = gltf_camera_nodes_with_zfar(path);
        break;
      }
  }

  for (unsigned i = 0; i < scene->mNumCameras; ++i) {
    const aiCamera& source = *scene->mCameras[i];
    CameraSource entry;
    Camera& camera = entry.camera;
    camera.name = source.mName.length > 0 ? source.mName.C_Str() : "camera " + std::to_string(i);
    entry.node = find_node(source.mName);
    if (!is_finite(source.mPosition) || !is_finite(source.mLookAt) || !is_finite(source.mUp) ||
        !std::isfinite(source.mHorizontalFOV) || !std::isfinite(source.mAspect) ||
        !std::isfinite(source.mClipPlaneNear) || !std::isfinite(source.mClipPlaneFar)) {
      fail("scene-nan", "camera " + in_quotes(camera.name) + " has non-finite parameters");
    }

    double vertical = 0;
    if (gltf) {
      vertical =
          source.mAspect > 0 ? source.mHorizontalFOV / source.mAspect : source.mHorizontalFOV;
    } else {
      const double aspect = source.mAspect > 0 ? source.mAspect : 1.0;
      vertical = 2 * std::atan(std::tan(0.5 * source.mHorizontalFOV) / aspect);
    }
    if (vertical > 0 && vertical < kPi) {
      camera.vertical_fov = float(vertical);
    } else {
      warnings.push_back({Severity::warning,
                          "camera-unsupported",
                          "camera " + in_quotes(camera.name) +
                              " is orthographic or has no usable field of view; rendering it "
                              "as a perspective camera of " +
                              std::to_string(camera.vertical_fov) + " rad",
                          {path},
                          {}});
    }
    camera.near_clip = std::max(source.mClipPlaneNear, 0.0f);
    camera.far_clip = std::max(source.mClipPlaneFar, 0.0f);
    if (gltf && source.mClipPlaneFar == 100.0f) {
      bool stated = false;  // the JSON unreadable here: 100 is far likelier Assimp's default
      if (zfar_stated) {
        const auto it = zfar_stated->find(source.mName.C_Str());
        stated = it != zfar_stated->end() && it->second;
      }
      if (!stated) camera.far_clip = 0;
    }

    // Camera space: -Z forward, +Y up. glTF's mPosition repeats the node translation (above).
    const Vec3 position = gltf ? Vec3{} : to_vec3(source.mPosition);
    Vec3 forward = normalize(to_vec3(source.mLookAt));
    Vec3 right = normalize(cross(forward, to_vec3(source.mUp)));
    if (length(forward) == 0 || length(right) == 0) {
      forward = {0, 0, -1};
      right = {1, 0, 0};
    }
    const Vec3 up = cross(right, forward);
    Mat4 local = Mat4::translate(position);
    for (int r = 0; r < 3; ++r) {
      local.m[r][0] = right[r];
      local.m[r][1] = up[r];
      local.m[r][2] = -forward[r];
    }
    camera.camera_to_world = local;
    cameras.push_back(std::move(entry));
  }
}

void SceneFile::Impl::load_lights() {
  const bool gltf = gltf2;
  for (unsigned i = 0; i < scene->mNumLights; ++i) {
    const aiLight& source = *scene->mLights[i];
    LightSource entry;
    Light& light = entry.light;
    light.name = source.mName.length > 0 ? source.mName.C_Str() : "light " + std::to_string(i);
    switch (source.mType) {
      case aiLightSource_POINT:
        light.type = Light::Type::point;
        break;
      case aiLightSource_SPOT:
        light.type = Light::Type::spot;
        break;
      case aiLightSource_DIRECTIONAL:
        light.type = Light::Type::directional;
        break;
      default:
        warnings.push_back({Severity::warning,
                            "light-unsupported",
                            "light " + in_quotes(light.name) +
                                " is not a point, spot or directional light; it is ignored",
                            {path},
                            {}});
        continue;
    }
    const aiColor3D& c = source.mColorDiffuse;
    if (!std::isfinite(c.r) || !std::isfinite(c.g) || !std::isfinite(c.b) ||
        !is_finite(source.mPosition) || !is_finite(source.mDirection) ||
        !std::isfinite(source.mAngleInnerCone) || !std::isfinite(source.mAngleOuterCone)) {
      fail("scene-nan", "light " + in_quotes(light.name) + " has non-finite parameters");
    }
    // Assimp multiplied the intensity into the colour; a colour's max component is 1.
    light.intensity = std::max({c.r, c.g, c.b, 0.0f});
    light.color = light.intensity > 0 ? Vec3{c.r, c.g, c.b} / light.intensity : Vec3{};
    if (light.type == Light::Type::spot) {
      const float half = gltf ? 1.0f : 0.5f;
      light.inner_cone = source.mAngleInnerCone * half;
      light.outer_cone = source.mAngleOuterCone * half;
    }
    light.position = to_vec3(source.mPosition);
    light.direction = to_vec3(source.mDirection);
    entry.node = find_node(source.mName);
    lights.push_back(std::move(entry));
  }
}

SceneFile SceneFile::load(const std::string& path, const LoadOptions& options) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) fail_malformed(path, "file-missing", "no such file");
  if (std::filesystem::is_directory(path, ec)) {
    fail_malformed(path, "file-is-folder", "is a folder, not a scene file");
  }
  if (!options.all_formats && !has_supported_extension(path)) {
    fail_malformed(path, "scene-format", "not a scene format inkpass reads", kSceneFormatsHint);
  }
  check_ply_header(path);
  check_glb_header(path);

  ImportedScene imported =
      import_scene_isolated(path, options.all_formats, options.import_timeout_seconds);
  auto impl = std::make_shared<Impl>();
  impl->path = path;
  impl->gltf2 = imported.gltf2;
  impl->warnings = std::move(imported.warnings);
  impl->scene = std::move(imported.scene);
  const aiScene& scene = *impl->scene;
  if (!scene.mRootNode) impl->fail("scene-empty", "the file has no scene nodes");

  impl->flatten_nodes();
  impl->bind_animation();
  impl->check_meshes();
  if (options.smooth_normals_degrees >= 0)
    impl->smooth_mesh_normals(options.smooth_normals_degrees);

  size_t triangles = 0;
  for (const auto& entry : impl->nodes) {
    for (unsigned k = 0; k < entry.node->mNumMeshes; ++k) {
      const unsigned m = entry.node->mMeshes[k];
      if (m >= scene.mNumMeshes) {
        impl->fail("scene-index", "node " + in_quotes(entry.node->mName.C_Str()) +
                                      " refers to mesh " + std::to_string(m) + " of " +
                                      std::to_string(scene.mNumMeshes));
      }
      if (scene.mMeshes[m]->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)
        triangles += scene.mMeshes[m]->mNumFaces;
    }
  }
  if (triangles == 0) {
    impl->fail("scene-empty", "the file has no triangles (points and lines are not rendered)");
  }
  if (triangles > options.max_triangles) {
    impl->fail("scene-too-large", std::to_string(triangles) + " triangles, over the limit of " +
                                      std::to_string(options.max_triangles));
  }

  impl->load_materials(options);
  impl->load_cameras();
  impl->load_lights();

  SceneFile file;
  file.impl_ = std::move(impl);
  return file;
}

const std::string& SceneFile::path() const {
  return impl_->path;
}

double SceneFile::animation_duration() const {
  return impl_->duration_seconds;
}

Scene SceneFile::evaluate(double seconds) const {
  const Impl& impl = *impl_;
  const aiScene& source = *impl.scene;
  // Every node's world transform at `at` seconds.
  auto world_at = [&](double at) {
    const double ticks = std::isfinite(at) ? at * impl.ticks_per_second : 0.0;
    std::vector<Mat4> world(impl.nodes.size());
    for (size_t i = 0; i < impl.nodes.size(); ++i) {
      const auto& entry = impl.nodes[i];
      const Mat4 local = entry.channel
                             ? animated_local(*entry.channel, entry.node->mTransformation, ticks)
                             : to_mat4(entry.node->mTransformation);
      world[i] = entry.parent < 0 ? local : world[size_t(entry.parent)] * local;
      if (!is_finite(world[i])) {
        impl.fail("scene-nan", "node " + in_quotes(entry.node->mName.C_Str()) +
                                   " has a non-finite world transform at " + std::to_string(at) +
                                   " s");
      }
    }
    return world;
  };
  const std::vector<Mat4> world = world_at(seconds);
  // The rest pose (time 0), for Pref: positions that move with each object as it animates.
  const std::vector<Mat4> rest = seconds == 0 ? world : world_at(0);

  Scene scene;
  scene.materials = impl.materials;
  scene.textures = impl.textures;
  scene.warnings = impl.warnings;
  bool any_position = false;
  for (size_t i = 0; i < impl.nodes.size(); ++i) {
    const aiNode& node = *impl.nodes[i].node;
    const Mat4& to_world = world[i];
    const NormalTransform normal_to_world = normal_transform(to_world);
    for (unsigned k = 0; k < node.mNumMeshes; ++k) {
      const unsigned index = node.mMeshes[k];
      const aiMesh& am = *source.mMeshes[index];
      if (!(am.mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;
      Mesh mesh;
      mesh.name = node.mName.length > 0 ? node.mName.C_Str() : mesh_label(am, index);
      mesh.material = am.mMaterialIndex < source.mNumMaterials ? int(am.mMaterialIndex) + 1 : 0;
      const SmoothedNormals* smooth =
          index < impl.smoothed.size() && impl.smoothed[index] ? &*impl.smoothed[index] : nullptr;
      const unsigned vertices = smooth ? unsigned(smooth->source_vertex.size()) : am.mNumVertices;
      // The file's vertex behind vertex v of this mesh.
      auto file_vertex = [&](unsigned v) { return smooth ? smooth->source_vertex[v] : v; };
      mesh.positions.resize(vertices);
      mesh.rest_positions.resize(vertices);
      mesh.normals.resize(vertices);
      for (unsigned v = 0; v < vertices; ++v) {
        const Vec3 p = to_world.transform_point(to_vec3(am.mVertices[file_vertex(v)]));
        if (!is_finite(p)) {
          impl.fail("scene-nan", "mesh " + in_quotes(mesh.name) + ": vertex " +
                                     std::to_string(file_vertex(v)) +
                                     " is not finite in world space " + describe(p) + " at " +
                                     std::to_string(seconds) + " s");
        }
        if (!within_scene_range(p)) {
          impl.fail("scene-range", "mesh " + in_quotes(mesh.name) + ": vertex " +
                                       std::to_string(file_vertex(v)) + " is at " + describe(p) +
                                       " in world space at " + std::to_string(seconds) + " s, " +
                                       kOutOfRange);
        }
        mesh.positions[v] = p;
        const Vec3 r = rest[i].transform_point(to_vec3(am.mVertices[file_vertex(v)]));
        mesh.rest_positions[v] = is_finite(r) && within_scene_range(r) ? r : p;
        const Vec3 n = smooth ? smooth->normals[v] : to_vec3(am.mNormals[v]);
        const Vec3 world_n = normalize(normal_to_world.apply(n));
        // Zero only on triangles a singular transform collapsed: they are never hit.
        mesh.normals[v] = length(world_n) > 0 ? world_n : normalize(n);
        if (any_position) {
          scene.bounds_min = min(scene.bounds_min, p);
          scene.bounds_max = max(scene.bounds_max, p);
        } else {
          scene.bounds_min = scene.bounds_max = p;
          any_position = true;
        }
      }
      if (const aiVector3D* uvs = am.mTextureCoords[0]) {
        mesh.uvs.resize(vertices);
        for (unsigned v = 0; v < vertices; ++v)
          mesh.uvs[v] = {uvs[file_vertex(v)].x, uvs[file_vertex(v)].y};
      }
      if (smooth) {
        mesh.indices = smooth->indices;
      } else {
        mesh.indices.reserve(size_t(am.mNumFaces) * 3);
        for (unsigned f = 0; f < am.mNumFaces; ++f) {
          const aiFace& face = am.mFaces[f];
          if (face.mNumIndices != 3) continue;
          mesh.indices.insert(mesh.indices.end(), face.mIndices, face.mIndices + 3);
        }
      }
      scene.meshes.push_back(std::move(mesh));
    }
  }

  for (const auto& entry : impl.cameras) {
    Camera camera = entry.camera;
    if (entry.node >= 0)
      camera.camera_to_world = rigid(world[size_t(entry.node)] * camera.camera_to_world);
    const Vec3 position = camera.camera_to_world.transform_point({0, 0, 0});
    if (!within_scene_range(position) || !is_finite(camera.camera_to_world)) {
      impl.fail("scene-range", "camera " + in_quotes(camera.name) + " is at " + describe(position) +
                                   " in world space, " + kOutOfRange);
    }
    scene.cameras.push_back(std::move(camera));
  }
  for (const auto& entry : impl.lights) {
    Light light = entry.light;
    if (entry.node >= 0) {
      const Mat4& to_world = world[size_t(entry.node)];
      light.position = to_world.transform_point(light.position);
      light.direction = to_world.transform_vector(light.direction);
    }
    if (!within_scene_range(light.position)) {
      impl.fail("scene-range", "light " + in_quotes(light.name) + " is at " +
                                   describe(light.position) + " in world space, " + kOutOfRange);
    }
    light.direction = normalize(light.direction);
    if (length(light.direction) == 0) light.direction = {0, 0, -1};
    scene.lights.push_back(std::move(light));
  }
  return scene;
}

}  // namespace inkpass::render
