// Scene loading through Assimp 5.2.5: tiny glTF files written here (JSON with a base64 data:
// buffer) check exact values through every Assimp quirk scene_loader.cpp handles; bad input
// must be a Failure with exit code 3; and the real models of Debian's assimp-testmodels either
// load or fail cleanly, never crash (the sanitizer build runs these too).

#include "render/scene_loader.h"

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "core/diagnostics.h"
#include "io/image_io.h"
#include "support/test_support.h"

namespace inkpass::render {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

constexpr int kFloat = 5126;
constexpr int kUnsignedShort = 5123;
const float kHalfSqrt2 = std::sqrt(0.5f);
const fs::path kModels = "/usr/share/assimp/models";  // Debian's assimp-testmodels

std::string base64(const std::string& bytes) {
  static const char* table = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (size_t i = 0; i < bytes.size(); i += 3) {
    uint32_t n = uint32_t(uint8_t(bytes[i])) << 16;
    if (i + 1 < bytes.size()) n |= uint32_t(uint8_t(bytes[i + 1])) << 8;
    if (i + 2 < bytes.size()) n |= uint32_t(uint8_t(bytes[i + 2]));
    out += table[(n >> 18) & 63];
    out += table[(n >> 12) & 63];
    out += i + 1 < bytes.size() ? table[(n >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? table[n & 63] : '=';
  }
  return out;
}

// A glTF 2.0 file assembled in memory, its one buffer inlined as a data: URI.
class Gltf {
 public:
  Gltf() {
    doc_["asset"] = {{"version", "2.0"}};
    doc_["scene"] = 0;
    doc_["scenes"] = json::array({json{{"nodes", json::array()}}});
  }

  int accessor(const void* data, size_t bytes, int component_type, const char* type, size_t count) {
    while (bin_.size() % 4) bin_.push_back('\0');
    const size_t offset = bin_.size();
    bin_.append(static_cast<const char*>(data), bytes);
    add("bufferViews", {{"buffer", 0}, {"byteOffset", offset}, {"byteLength", bytes}});
    return add("accessors", {{"bufferView", doc_["bufferViews"].size() - 1},
                             {"componentType", component_type},
                             {"type", type},
                             {"count", count}});
  }
  int floats(const std::vector<float>& values, const char* type, size_t components) {
    return accessor(values.data(), values.size() * sizeof(float), kFloat, type,
                    values.size() / components);
  }
  int indices(const std::vector<uint16_t>& values) {
    return accessor(values.data(), values.size() * sizeof(uint16_t), kUnsignedShort, "SCALAR",
                    values.size());
  }
  // One indexed triangle-list primitive; normals and uvs may be empty.
  int mesh(const std::vector<float>& positions, const std::vector<uint16_t>& triangles,
           const std::vector<float>& normals = {}, const std::vector<float>& uvs = {},
           int material = -1) {
    json attributes = {{"POSITION", floats(positions, "VEC3", 3)}};
    if (!normals.empty()) attributes["NORMAL"] = floats(normals, "VEC3", 3);
    if (!uvs.empty()) attributes["TEXCOORD_0"] = floats(uvs, "VEC2", 2);
    json primitive = {{"attributes", attributes}, {"indices", indices(triangles)}};
    if (material >= 0) primitive["material"] = material;
    return add("meshes", {{"primitives", json::array({primitive})}});
  }
  int add(const std::string& array, json value) {
    doc_[array].push_back(std::move(value));
    return int(doc_[array].size()) - 1;
  }
  void root(int node) { doc_["scenes"][0]["nodes"].push_back(node); }
  int light(json light) {
    doc_["extensionsUsed"] = json::array({"KHR_lights_punctual"});
    doc_["extensions"]["KHR_lights_punctual"]["lights"].push_back(std::move(light));
    return int(doc_["extensions"]["KHR_lights_punctual"]["lights"].size()) - 1;
  }
  json& doc() { return doc_; }

  std::string write(const std::string& path) const {
    json out = doc_;
    if (!bin_.empty()) {
      out["buffers"] =
          json::array({{{"byteLength", bin_.size()},
                        {"uri", "data:application/octet-stream;base64," + base64(bin_)}}});
    }
    test::write_bytes(path, out.dump(2));
    return path;
  }

 private:
  json doc_;
  std::string bin_;
};

const std::vector<float> kTriangle = {1, 0, 0, 0, 1, 0, 0, 0, 1};

::testing::AssertionResult near(Vec3 actual, Vec3 expected, float tolerance = 1e-5f) {
  const Vec3 d = actual - expected;
  if (std::abs(d.x) <= tolerance && std::abs(d.y) <= tolerance && std::abs(d.z) <= tolerance)
    return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << "(" << actual.x << ", " << actual.y << ", " << actual.z << ") is not (" << expected.x
         << ", " << expected.y << ", " << expected.z << ")";
}

// The world position of a mesh's k-th triangle corner: indices keep the file's order even if
// Assimp reorders or merges vertices.
Vec3 corner(const Mesh& mesh, size_t k) {
  return mesh.positions.at(mesh.indices.at(k));
}

const Mesh& mesh_named(const Scene& scene, const std::string& name) {
  for (const auto& mesh : scene.meshes)
    if (mesh.name == name) return mesh;
  throw std::runtime_error("no mesh named " + name);
}

template <class T>
const T& named(const std::vector<T>& items, const std::string& name) {
  for (const auto& item : items)
    if (item.name == name) return item;
  throw std::runtime_error("nothing named " + name);
}

Failure load_failure(const std::string& path, const LoadOptions& options = {}) {
  try {
    SceneFile::load(path, options);
  } catch (const Failure& failure) {
    return failure;
  }
  ADD_FAILURE() << "no Failure for " << path;
  return Failure({}, ExitCode::ok);
}

void expect_malformed(const std::string& path, const std::string& code) {
  const Failure failure = load_failure(path);
  EXPECT_EQ(failure.exit_code(), ExitCode::malformed_input) << failure.what();
  EXPECT_EQ(failure.diagnostic().code, code) << failure.what();
  EXPECT_EQ(failure.diagnostic().where.file, path) << failure.what();
}

// ---------------------------------------------------------------------------------------------
// Geometry

TEST(SceneLoader, WorldPositionsThroughTheNodeHierarchy) {
  test::ScratchDir dir;
  Gltf gltf;
  const int mesh = gltf.mesh(kTriangle, {0, 1, 2});
  const int child =
      gltf.add("nodes", {{"name", "child"}, {"mesh", mesh}, {"translation", {0, 1, 0}}});
  // T(1,2,3) * Rz(90 degrees) * S(2), then the child's T(0,1,0).
  gltf.root(gltf.add("nodes", {{"name", "parent"},
                               {"children", {child}},
                               {"translation", {1, 2, 3}},
                               {"rotation", {0, 0, kHalfSqrt2, kHalfSqrt2}},
                               {"scale", {2, 2, 2}}}));
  const SceneFile file = SceneFile::load(gltf.write(dir.file("tree.gltf")));
  const Scene scene = file.evaluate(0);
  ASSERT_EQ(scene.meshes.size(), 1u);
  const Mesh& m = scene.meshes[0];
  EXPECT_EQ(m.name, "child");
  ASSERT_EQ(m.indices.size(), 3u);
  EXPECT_TRUE(near(corner(m, 0), {-1, 4, 3}));
  EXPECT_TRUE(near(corner(m, 1), {-3, 2, 3}));
  EXPECT_TRUE(near(corner(m, 2), {-1, 2, 5}));
  EXPECT_TRUE(near(scene.bounds_min, {-3, 2, 3}));
  EXPECT_TRUE(near(scene.bounds_max, {-1, 4, 5}));
  EXPECT_EQ(file.path(), dir.file("tree.gltf"));
  EXPECT_EQ(file.animation_duration(), 0.0);
}

TEST(SceneLoader, OneMeshPerNodeInstanceNamedAfterTheNode) {
  test::ScratchDir dir;
  Gltf gltf;
  const int mesh = gltf.mesh(kTriangle, {0, 1, 2});
  gltf.root(gltf.add("nodes", {{"name", "left"}, {"mesh", mesh}, {"translation", {-5, 0, 0}}}));
  gltf.root(gltf.add("nodes", {{"name", "right"}, {"mesh", mesh}, {"translation", {5, 0, 0}}}));
  const Scene scene = SceneFile::load(gltf.write(dir.file("two.gltf"))).evaluate(0);
  ASSERT_EQ(scene.meshes.size(), 2u);
  EXPECT_TRUE(near(corner(mesh_named(scene, "left"), 0), {-4, 0, 0}));
  EXPECT_TRUE(near(corner(mesh_named(scene, "right"), 0), {6, 0, 0}));
}

TEST(SceneLoader, NormalsTransformByTheInverseTranspose) {
  test::ScratchDir dir;
  Gltf gltf;
  // The plane x + y = 1 and its unit normal.
  const std::vector<float> plane = {1, 0, 0, 0, 1, 0, 1, 0, 1};
  std::vector<float> normals;
  for (int i = 0; i < 3; ++i) normals.insert(normals.end(), {kHalfSqrt2, kHalfSqrt2, 0});
  const int mesh = gltf.mesh(plane, {0, 1, 2}, normals);
  gltf.root(gltf.add("nodes", {{"name", "stretched"}, {"mesh", mesh}, {"scale", {1, 4, 1}}}));
  gltf.root(gltf.add("nodes", {{"name", "mirrored"}, {"mesh", mesh}, {"scale", {-1, 1, 1}}}));
  const Scene scene = SceneFile::load(gltf.write(dir.file("normals.gltf"))).evaluate(0);

  // Stretched by 4 along y the plane is x + y/4 = 1: normal (1, 1/4, 0), not M * n = (1, 4, 0).
  const Mesh& stretched = mesh_named(scene, "stretched");
  const Vec3 expected = normalize({1, 0.25f, 0});
  for (const Vec3& n : stretched.normals) EXPECT_TRUE(near(n, expected));
  const Vec3 edge = corner(stretched, 1) - corner(stretched, 0);
  EXPECT_NEAR(dot(stretched.normals[stretched.indices[0]], edge), 0, 1e-5);
  // A mirror keeps the normal on the same side of the surface.
  for (const Vec3& n : mesh_named(scene, "mirrored").normals)
    EXPECT_TRUE(near(n, {-kHalfSqrt2, kHalfSqrt2, 0}));
}

TEST(SceneLoader, MissingNormalsAreGeneratedAndZeroNormalsRepaired) {
  test::ScratchDir dir;
  Gltf gltf;
  const std::vector<float> flat = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  gltf.root(gltf.add("nodes", {{"name", "generated"}, {"mesh", gltf.mesh(flat, {0, 1, 2})}}));
  const std::vector<float> zero(9, 0.0f);
  gltf.root(gltf.add("nodes", {{"name", "zero"}, {"mesh", gltf.mesh(flat, {0, 1, 2}, zero)}}));
  const Scene scene = SceneFile::load(gltf.write(dir.file("n.gltf"))).evaluate(0);
  for (const char* name : {"generated", "zero"})
    for (const Vec3& n : mesh_named(scene, name).normals) EXPECT_TRUE(near(n, {0, 0, 1})) << name;
  ASSERT_EQ(scene.warnings.size(), 1u);
  EXPECT_EQ(scene.warnings[0].code, "mesh-normals");
  EXPECT_EQ(scene.warnings[0].severity, Severity::warning);
}

// --smooth-normals: a faceted OBJ (one normal per face, as exporters write hard-edged
// meshes) comes back with one normal per position, the mean of its faces'.
TEST(SceneLoader, SmoothNormalsReplaceTheFilesFacetedOnes) {
  test::ScratchDir dir;
  // A square pyramid: four sides meeting at the apex, each side its own three vertices.
  std::string obj = "v 0 1 0\nv -1 0 -1\nv 1 0 -1\nv 1 0 1\nv -1 0 1\n";
  const int sides[4][2] = {{4, 3}, {3, 2}, {2, 5}, {5, 4}};
  for (int f = 0; f < 4; ++f) {
    const Vec3 a{0, 1, 0};  // the apex
    auto at = [](int i) {
      const Vec3 p[] = {{0, 1, 0}, {-1, 0, -1}, {1, 0, -1}, {1, 0, 1}, {-1, 0, 1}};
      return p[i - 1];
    };
    const Vec3 n = normalize(cross(at(sides[f][0]) - a, at(sides[f][1]) - a));
    obj +=
        "vn " + std::to_string(n.x) + " " + std::to_string(n.y) + " " + std::to_string(n.z) + "\n";
    const std::string vn = std::to_string(f + 1);
    obj += "f 1//" + vn + " " + std::to_string(sides[f][0]) + "//" + vn + " " +
           std::to_string(sides[f][1]) + "//" + vn + "\n";
  }
  test::write_bytes(dir.file("pyramid.obj"), obj);
  auto apex_normals = [&](float degrees) {
    LoadOptions options;
    options.smooth_normals_degrees = degrees;
    const Scene scene = SceneFile::load(dir.file("pyramid.obj"), options).evaluate(0);
    std::vector<Vec3> at_apex;
    for (const Mesh& mesh : scene.meshes)
      for (size_t v = 0; v < mesh.positions.size(); ++v)
        if (near(mesh.positions[v], {0, 1, 0})) at_apex.push_back(mesh.normals[v]);
    return at_apex;
  };
  // The file's: four apex vertices, each with its face's normal.
  const std::vector<Vec3> file = apex_normals(-1);
  ASSERT_EQ(file.size(), 4u);
  EXPECT_LT(dot(file[0], file[1]), 0.9f);
  // Neighbouring sides' normals are 60 degrees apart, opposite ones 90: 100 smooths all
  // four into one straight up; 50 keeps the four.
  for (const Vec3& n : apex_normals(100)) EXPECT_TRUE(near(n, {0, 1, 0}, 1e-4f));
  const std::vector<Vec3> kept = apex_normals(50);
  ASSERT_EQ(kept.size(), 4u);
  EXPECT_LT(dot(kept[0], kept[1]), 0.9f);
}

TEST(SceneLoader, UvsKeepAssimpsBottomUpV) {
  test::ScratchDir dir;
  Gltf gltf;
  // glTF's v grows downwards; Assimp flips it, and the loader keeps Assimp's v.
  const int mesh = gltf.mesh(kTriangle, {0, 1, 2}, {}, {0, 0, 1, 0, 0.25f, 0.75f});
  gltf.root(gltf.add("nodes", {{"name", "uv"}, {"mesh", mesh}}));
  const Mesh m = SceneFile::load(gltf.write(dir.file("uv.gltf"))).evaluate(0).meshes.at(0);
  ASSERT_EQ(m.uvs.size(), m.positions.size());
  const auto uv = [&](size_t k) { return m.uvs.at(m.indices.at(k)); };
  EXPECT_FLOAT_EQ(uv(0).x, 0);
  EXPECT_FLOAT_EQ(uv(0).y, 1);
  EXPECT_FLOAT_EQ(uv(1).x, 1);
  EXPECT_FLOAT_EQ(uv(1).y, 1);
  EXPECT_FLOAT_EQ(uv(2).x, 0.25f);
  EXPECT_FLOAT_EQ(uv(2).y, 0.25f);
}

// ---------------------------------------------------------------------------------------------
// Materials and textures

// A 2x2 PNG: top row red, green; bottom row blue, white.
std::string write_quad_png(const std::string& path) {
  Image image(2, 2);
  const float rgb[4][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 1}};
  const char* names[3] = {"R", "G", "B"};
  for (int c = 0; c < 3; ++c) {
    Plane& p = image.add_channel(names[c]);
    for (int i = 0; i < 4; ++i) p.at(i % 2, i / 2) = rgb[i][c];
  }
  io::WriteOptions options;
  options.data = true;  // 0 and 1 are the same in sRGB and linear
  io::write_image(image, path, options);
  return path;
}

TEST(SceneLoader, BaseColourFactorAndDefaultMaterial) {
  test::ScratchDir dir;
  Gltf gltf;
  const int material = gltf.add(
      "materials",
      {{"name", "paint"}, {"pbrMetallicRoughness", {{"baseColorFactor", {0.25, 0.5, 0.75, 1}}}}});
  gltf.root(gltf.add("nodes",
                     {{"name", "a"}, {"mesh", gltf.mesh(kTriangle, {0, 1, 2}, {}, {}, material)}}));
  const Scene scene = SceneFile::load(gltf.write(dir.file("m.gltf"))).evaluate(0);
  ASSERT_FALSE(scene.materials.empty());
  EXPECT_EQ(scene.materials[0].base_color, (Vec3{0.8f, 0.8f, 0.8f}));
  const Material& m = scene.materials.at(size_t(scene.meshes.at(0).material));
  EXPECT_EQ(m.name, "paint");
  EXPECT_EQ(m.base_color, (Vec3{0.25f, 0.5f, 0.75f}));
  EXPECT_EQ(m.base_color_texture, -1);
  EXPECT_TRUE(scene.warnings.empty());
}

Gltf textured_quad(const std::string& image_uri) {
  Gltf gltf;
  gltf.add("images", {{"uri", image_uri}});
  gltf.add("textures", {{"source", 0}});
  const int material = gltf.add(
      "materials",
      {{"name", "paper"}, {"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}});
  // glTF uv (0.25, 0.25) is the centre of the image's top-left texel.
  const std::vector<float> uvs = {0.25f, 0.25f, 0.75f, 0.75f, 0.25f, 0.75f};
  gltf.root(gltf.add(
      "nodes", {{"name", "quad"}, {"mesh", gltf.mesh(kTriangle, {0, 1, 2}, {}, uvs, material)}}));
  return gltf;
}

void expect_quad_texture(const Scene& scene, size_t warnings = 0) {
  const Mesh& m = scene.meshes.at(0);
  const Material& material = scene.materials.at(size_t(m.material));
  ASSERT_GE(material.base_color_texture, 0);
  const Texture& texture = scene.textures->at(size_t(material.base_color_texture));
  ASSERT_EQ(texture.width, 2);
  ASSERT_EQ(texture.height, 2);
  // The texture follows the image the glTF file names, through Assimp's flipped v.
  const auto at = [&](size_t k) { return texture.sample_rgb(m.uvs.at(m.indices.at(k))); };
  EXPECT_TRUE(near(at(0), {1, 0, 0}));  // top left
  EXPECT_TRUE(near(at(1), {1, 1, 1}));  // bottom right
  EXPECT_TRUE(near(at(2), {0, 0, 1}));  // bottom left
  EXPECT_EQ(scene.warnings.size(), warnings);
}

TEST(SceneLoader, TextureFileFollowsTheGltfImageOrientation) {
  test::ScratchDir dir;
  write_quad_png(dir.file("quad.png"));
  const Scene scene =
      SceneFile::load(textured_quad("quad.png").write(dir.file("t.gltf"))).evaluate(0);
  expect_quad_texture(scene);
  EXPECT_EQ(scene.textures->at(0).name, dir.file("quad.png"));
}

TEST(SceneLoader, EmbeddedPngTextureIsDecodedFromMemory) {
  test::ScratchDir dir;
  const std::string png = test::read_bytes(write_quad_png(dir.file("quad.png")));
  fs::remove(dir.file("quad.png"));
  const std::string path = dir.file("embedded.gltf");
  const Scene scene =
      SceneFile::load(textured_quad("data:image/png;base64," + base64(png)).write(path))
          .evaluate(0);
  expect_quad_texture(scene);
  EXPECT_EQ(scene.textures->at(0).name, path + "#embedded 0");
}

TEST(SceneLoader, MissingTextureIsAWarningNotAFailure) {
  test::ScratchDir dir;
  const std::string path = textured_quad("nothere.png").write(dir.file("t.gltf"));
  const Scene scene = SceneFile::load(path).evaluate(0);
  ASSERT_EQ(scene.meshes.size(), 1u);
  EXPECT_EQ(scene.materials.at(size_t(scene.meshes[0].material)).base_color_texture, -1);
  EXPECT_TRUE(scene.textures->empty());
  ASSERT_EQ(scene.warnings.size(), 1u);
  const Diagnostic& warning = scene.warnings[0];
  EXPECT_EQ(warning.severity, Severity::warning);
  EXPECT_EQ(warning.code, "texture-missing");
  EXPECT_EQ(warning.where.file, path);
  EXPECT_NE(warning.message.find("nothere.png"), std::string::npos) << warning.message;
}

TEST(SceneLoader, TextureWithAForeignAbsolutePathIsFoundBesideTheScene) {
  test::ScratchDir dir;
  write_quad_png(dir.file("quad.png"));
  const std::string path =
      textured_quad("D:\\artist\\textures\\quad.png").write(dir.file("t.gltf"));
  const Scene scene = SceneFile::load(path).evaluate(0);
  expect_quad_texture(scene, 1);  // texture-path, naming the file used
  EXPECT_EQ(scene.textures->at(0).name, dir.file("quad.png"));
}

// The quad's 2x2 texture in another format, written by OIIO ("targa", "bmp").
std::string write_quad_as(const std::string& path) {
  const unsigned char rgb[12] = {255, 0, 0, 0, 255, 0, 0, 0, 255, 255, 255, 255};
  auto out = OIIO::ImageOutput::create(path);
  EXPECT_TRUE(out && out->open(path, OIIO::ImageSpec(2, 2, 3, OIIO::TypeDesc::UINT8)));
  EXPECT_TRUE(out->write_image(OIIO::TypeDesc::UINT8, rgb));
  EXPECT_TRUE(out->close());
  return path;
}

// Scene files name TGA and BMP textures (Collada's duck, MD2 and 3DS models): they are read,
// TGA by its name and header, BMP by its magic number. As images anywhere else they stay
// refused.
TEST(SceneLoader, TgaAndBmpTexturesAreRead) {
  test::ScratchDir dir;
  for (const char* name : {"quad.tga", "quad.bmp"}) {
    write_quad_as(dir.file(name));
    const Scene scene =
        SceneFile::load(textured_quad(name).write(dir.file(std::string(name) + ".gltf")))
            .evaluate(0);
    expect_quad_texture(scene);
    EXPECT_EQ(scene.textures->at(0).name, dir.file(name));
    try {
      io::read_image(dir.file(name));
      ADD_FAILURE() << name << " read as an image outside a scene";
    } catch (const Failure& f) {
      EXPECT_EQ(f.diagnostic().code, "image-format") << name;
    }
  }
  // A .tga whose header is not TGA's is not handed to the TGA reader.
  test::write_bytes(dir.file("fake.tga"), std::string(64, '\xff'));
  const Scene fake =
      SceneFile::load(textured_quad("fake.tga").write(dir.file("f.gltf"))).evaluate(0);
  ASSERT_EQ(fake.warnings.size(), 1u);
  EXPECT_NE(fake.warnings[0].message.find("not an OpenEXR, PNG, JPEG, TIFF, BMP or TGA file"),
            std::string::npos)
      << fake.warnings[0].message;
}

// A path written on another machine: Windows separators, a drive, other letter case. The
// file is found beside the scene, and a warning names the path used.
TEST(SceneLoader, TexturePathsMatchRegardlessOfCaseAndSayWhatTheyUsed) {
  test::ScratchDir dir;
  fs::create_directories(dir.path() / "Textures");
  write_quad_png(dir.file("Textures/Quad.png"));
  for (const char* written : {"textures\\QUAD.PNG", "C:\\Project\\textures\\quad.png",
                              "/home/artist/TEXTURES/quad.PNG"}) {
    const std::string path = textured_quad(written).write(dir.file("t.gltf"));
    const Scene scene = SceneFile::load(path).evaluate(0);
    const Texture* texture = scene.textures->empty() ? nullptr : &scene.textures->at(0);
    ASSERT_NE(texture, nullptr) << written;
    EXPECT_EQ(texture->name, dir.file("Textures/Quad.png")) << written;
    ASSERT_EQ(scene.warnings.size(), 1u) << written;
    EXPECT_EQ(scene.warnings[0].code, "texture-path");
    EXPECT_NE(scene.warnings[0].message.find("is not where the file says: using '" +
                                             dir.file("Textures/Quad.png") + "'"),
              std::string::npos)
        << scene.warnings[0].message;
  }
}

TEST(SceneLoader, TextureOverThePixelCapIsAWarning) {
  test::ScratchDir dir;
  write_quad_png(dir.file("quad.png"));
  LoadOptions options;
  options.max_texture_pixels = 3;
  const Scene scene =
      SceneFile::load(textured_quad("quad.png").write(dir.file("t.gltf")), options).evaluate(0);
  EXPECT_TRUE(scene.textures->empty());
  ASSERT_EQ(scene.warnings.size(), 1u);
  EXPECT_EQ(scene.warnings[0].code, "texture-missing");
  EXPECT_NE(scene.warnings[0].message.find("over the limit"), std::string::npos);
}

TEST(SceneLoader, UnpremultipliesTexturesWithAlpha) {
  test::ScratchDir dir;
  Image image(2, 2);
  for (const char* name : {"R", "G", "B", "A"}) {
    Plane& p = image.add_channel(name);
    for (int i = 0; i < 4; ++i) p.at(i % 2, i / 2) = 0.5f;  // premultiplied: colour 1, alpha 0.5
  }
  image.find("G")->at(0, 0) = 0;
  io::write_image(image, dir.file("quad.png"));
  const Scene scene =
      SceneFile::load(textured_quad("quad.png").write(dir.file("t.gltf"))).evaluate(0);
  const Texture& t = scene.textures->at(0);
  // 8-bit sRGB rounding: within a code value.
  EXPECT_NEAR(t.rgba[0], 1.0f, 0.01f);
  EXPECT_NEAR(t.rgba[1], 0.0f, 0.01f);
  EXPECT_NEAR(t.rgba[3], 0.5f, 0.01f);
  EXPECT_NEAR(t.rgba[4], 1.0f, 0.01f);
}

// ---------------------------------------------------------------------------------------------
// Cameras and lights

TEST(SceneLoader, CameraFromGltfRecoversYfovClipsAndPlacement) {
  test::ScratchDir dir;
  Gltf gltf;
  gltf.root(gltf.add("nodes", {{"name", "thing"}, {"mesh", gltf.mesh(kTriangle, {0, 1, 2})}}));
  gltf.add("cameras", {{"type", "perspective"},
                       {"perspective", {{"yfov", 0.5}, {"aspectRatio", 1.5}, {"znear", 0.125}}}});
  gltf.add("cameras", {{"type", "perspective"},
                       {"perspective", {{"yfov", 0.7}, {"znear", 0.5}, {"zfar", 100}}}});
  // A quarter turn about +Y: the camera looks down world -X from (1, 2, 3).
  gltf.root(gltf.add("nodes", {{"name", "main"},
                               {"camera", 0},
                               {"translation", {1, 2, 3}},
                               {"rotation", {0, kHalfSqrt2, 0, kHalfSqrt2}}}));
  gltf.root(gltf.add("nodes", {{"name", "far"}, {"camera", 1}, {"translation", {0, 0, 9}}}));
  gltf.add("cameras", {{"type", "orthographic"},
                       {"orthographic", {{"xmag", 1}, {"ymag", 1}, {"znear", 0}, {"zfar", 10}}}});
  gltf.root(gltf.add("nodes", {{"name", "plan"}, {"camera", 2}}));
  const Scene scene = SceneFile::load(gltf.write(dir.file("cam.gltf"))).evaluate(0);
  ASSERT_EQ(scene.cameras.size(), 3u);
  // Orthographic cameras are not supported: kept as the default perspective, with a warning.
  EXPECT_EQ(named(scene.cameras, "plan").vertical_fov, Camera{}.vertical_fov);
  ASSERT_EQ(scene.warnings.size(), 1u);
  EXPECT_EQ(scene.warnings[0].code, "camera-unsupported");

  // Assimp reports yfov * aspect = 0.75 and zfar 100 for the missing one.
  const Camera& main = named(scene.cameras, "main");
  EXPECT_FLOAT_EQ(main.vertical_fov, 0.5f);
  EXPECT_FLOAT_EQ(main.near_clip, 0.125f);
  EXPECT_EQ(main.far_clip, 0.0f);
  // Assimp also copies the translation into mPosition: applied once, not twice.
  EXPECT_TRUE(near(main.camera_to_world.transform_point({0, 0, 0}), {1, 2, 3}));
  EXPECT_TRUE(near(main.camera_to_world.transform_vector({0, 0, -1}), {-1, 0, 0}));
  EXPECT_TRUE(near(main.camera_to_world.transform_vector({0, 1, 0}), {0, 1, 0}));

  const Camera& far = named(scene.cameras, "far");
  EXPECT_FLOAT_EQ(far.vertical_fov, 0.7f);  // no aspect ratio: Assimp passes yfov through
  EXPECT_EQ(far.far_clip, 100.0f);          // stated in the file: kept
  EXPECT_TRUE(near(far.camera_to_world.transform_point({0, 0, 0}), {0, 0, 9}));
}

TEST(SceneLoader, PointAndSpotLightsRecoverIntensityAndColour) {
  test::ScratchDir dir;
  Gltf gltf;
  gltf.root(gltf.add("nodes", {{"name", "thing"}, {"mesh", gltf.mesh(kTriangle, {0, 1, 2})}}));
  const int point = gltf.light({{"type", "point"}, {"color", {1, 0.5, 0.25}}, {"intensity", 5}});
  const int spot = gltf.light({{"type", "spot"},
                               {"intensity", 2},
                               {"spot", {{"innerConeAngle", 0.2}, {"outerConeAngle", 0.6}}}});
  const int dark = gltf.light({{"type", "directional"}, {"intensity", 0}});
  const auto light_node = [&](const char* name, int light, json extra) {
    extra["name"] = name;
    extra["extensions"] = {{"KHR_lights_punctual", {{"light", light}}}};
    gltf.root(gltf.add("nodes", extra));
  };
  light_node("bulb", point, {{"translation", {0, 5, 0}}});
  // A quarter turn about -X: the spot's -Z becomes world -Y (pointing down).
  light_node("lamp", spot,
             {{"translation", {1, 4, 0}}, {"rotation", {-kHalfSqrt2, 0, 0, kHalfSqrt2}}});
  light_node("off", dark, json::object());
  const Scene scene = SceneFile::load(gltf.write(dir.file("lights.gltf"))).evaluate(0);
  ASSERT_EQ(scene.lights.size(), 3u);

  const Light& bulb = named(scene.lights, "bulb");
  EXPECT_EQ(bulb.type, Light::Type::point);
  EXPECT_FLOAT_EQ(bulb.intensity, 5);
  EXPECT_TRUE(near(bulb.color, {1, 0.5f, 0.25f}));
  EXPECT_TRUE(near(bulb.position, {0, 5, 0}));

  const Light& lamp = named(scene.lights, "lamp");
  EXPECT_EQ(lamp.type, Light::Type::spot);
  EXPECT_FLOAT_EQ(lamp.intensity, 2);
  EXPECT_TRUE(near(lamp.color, {1, 1, 1}));
  EXPECT_TRUE(near(lamp.position, {1, 4, 0}));
  EXPECT_TRUE(near(lamp.direction, {0, -1, 0}));
  EXPECT_FLOAT_EQ(lamp.inner_cone, 0.2f);  // KHR_lights_punctual's half angles, as given
  EXPECT_FLOAT_EQ(lamp.outer_cone, 0.6f);

  const Light& off = named(scene.lights, "off");
  EXPECT_EQ(off.type, Light::Type::directional);
  EXPECT_EQ(off.intensity, 0.0f);
  EXPECT_EQ(off.color, (Vec3{0, 0, 0}));
  EXPECT_TRUE(near(off.direction, {0, 0, -1}));
}

// ---------------------------------------------------------------------------------------------
// Animation

TEST(SceneLoader, AnimatedNodeIsInterpolatedAndClamped) {
  test::ScratchDir dir;
  Gltf gltf;
  const int mesh = gltf.mesh(kTriangle, {0, 1, 2});
  const int camera = gltf.add(
      "cameras", {{"type", "perspective"}, {"perspective", {{"yfov", 0.5}, {"znear", 0.1}}}});
  const int eye =
      gltf.add("nodes", {{"name", "eye"}, {"camera", camera}, {"translation", {0, 0, 5}}});
  const int spinner = gltf.add("nodes", {{"name", "spinner"}, {"mesh", mesh}, {"children", {eye}}});
  gltf.root(spinner);
  const int times = gltf.floats({0, 2}, "SCALAR", 1);
  const int moves = gltf.floats({0, 0, 0, 10, 0, 0}, "VEC3", 3);
  const int turns = gltf.floats({0, 0, 0, 1, 0, 0, kHalfSqrt2, kHalfSqrt2}, "VEC4", 4);
  gltf.add(
      "animations",
      {{"samplers", {{{"input", times}, {"output", moves}}, {{"input", times}, {"output", turns}}}},
       {"channels",
        {{{"sampler", 0}, {"target", {{"node", spinner}, {"path", "translation"}}}},
         {{"sampler", 1}, {"target", {{"node", spinner}, {"path", "rotation"}}}}}}});
  const SceneFile file = SceneFile::load(gltf.write(dir.file("anim.gltf")));
  EXPECT_DOUBLE_EQ(file.animation_duration(), 2.0);

  // Corner 0 is (1, 0, 0) in the node: translated along x, turned up to 90 degrees about z.
  const auto at = [&](double seconds) { return corner(file.evaluate(seconds).meshes.at(0), 0); };
  EXPECT_TRUE(near(at(0), {1, 0, 0}));
  EXPECT_TRUE(near(at(-1), {1, 0, 0}));
  EXPECT_TRUE(near(at(1), {5 + kHalfSqrt2, kHalfSqrt2, 0}));  // slerp: 45 degrees mid-way
  EXPECT_TRUE(near(at(2), {10, 1, 0}));
  EXPECT_TRUE(near(at(7), {10, 1, 0}));
  EXPECT_TRUE(near(at(std::numeric_limits<double>::quiet_NaN()), {1, 0, 0}));
  // The rest pose (Pref) is time 0's at every time: it moves with the object.
  for (double seconds : {0.0, 1.0, 2.0})
    EXPECT_TRUE(near(file.evaluate(seconds).meshes.at(0).rest_positions.at(0), {1, 0, 0}))
        << seconds;
  // Cameras (and lights) follow their animated nodes.
  const Camera eye_late = file.evaluate(3).cameras.at(0);
  EXPECT_TRUE(near(eye_late.camera_to_world.transform_point({0, 0, 0}), {10, 0, 5}));
  EXPECT_TRUE(near(eye_late.camera_to_world.transform_vector({1, 0, 0}), {0, 1, 0}));
}

// ---------------------------------------------------------------------------------------------
// Bad input

TEST(SceneLoader, MissingFile) {
  test::ScratchDir dir;
  expect_malformed(dir.file("absent.gltf"), "file-missing");
  expect_malformed(dir.path().string(), "file-is-folder");
}

// A GLB whose chunk declares more bytes than the file holds is refused before Assimp sees it:
// Assimp 5.2 allocated a 4 GB chunk for a 1.8 KB file (fuzz_scene found it). A header whose
// total length is a little off is left to Assimp, which reads such files.
TEST(SceneLoader, GlbChunkLongerThanTheFileIsMalformed) {
  test::ScratchDir dir;
  std::string glb =
      test::read_bytes(std::string(INKPASS_SOURCE_DIR) +
                       "/tests/fuzz/regressions/scene/glb-chunk-longer-than-the-file");
  glb.erase(0, 1);  // the fuzzer's first byte picks the extension
  test::write_bytes(dir.file("long.glb"), glb);
  const Failure failure = load_failure(dir.file("long.glb"));
  EXPECT_EQ(failure.exit_code(), ExitCode::malformed_input);
  EXPECT_EQ(failure.diagnostic().message,
            "malformed GLB: chunk 0 at byte 12 declares 4261412864 bytes; 1836 are left");
  // glTF 1's one content block, likewise.
  std::string v1 = glb;
  v1[4] = 1;
  test::write_bytes(dir.file("v1.glb"), v1);
  EXPECT_EQ(load_failure(dir.file("v1.glb")).diagnostic().message,
            "malformed GLB: the content at byte 12 declares 4261412864 bytes; 1836 are left");
  // assimp-testmodels' glTF 1 box, whose header's length is 33 bytes past its end, reaches
  // Assimp (whose Debian build has no glTF 1 reader: what it says is its own).
  const std::string box = (kModels / "glTF/BoxTextured-glTF-Binary/BoxTextured.glb").string();
  if (!std::filesystem::exists(box)) INKPASS_SKIP_OPTIONAL("assimp-testmodels is not installed");
  try {
    SceneFile::load(box, LoadOptions{});
  } catch (const Failure& f) {
    EXPECT_EQ(f.diagnostic().message.find("malformed GLB"), std::string::npos)
        << f.diagnostic().message;
  }
}

TEST(SceneLoader, OutOfRangeIndexIsMalformed) {
  test::ScratchDir dir;
  // glTF: Assimp drops the triangle, which leaves none.
  Gltf gltf;
  gltf.root(gltf.add("nodes", {{"name", "bad"}, {"mesh", gltf.mesh(kTriangle, {0, 1, 7})}}));
  const Failure failure = load_failure(gltf.write(dir.file("oor.gltf")));
  EXPECT_EQ(failure.exit_code(), ExitCode::malformed_input);
  EXPECT_EQ(failure.diagnostic().where.file, dir.file("oor.gltf"));
  // PLY: Assimp's validation step reports it.
  test::write_bytes(dir.file("oor.ply"),
                    "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float "
                    "y\nproperty float z\nelement face 1\nproperty list uchar int "
                    "vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n");
  expect_malformed(dir.file("oor.ply"), "scene-index");
}

TEST(SceneLoader, NanPositionIsMalformed) {
  test::ScratchDir dir;
  Gltf gltf;
  std::vector<float> positions = kTriangle;
  positions[4] = std::numeric_limits<float>::quiet_NaN();
  gltf.root(gltf.add("nodes", {{"name", "bad"}, {"mesh", gltf.mesh(positions, {0, 1, 2})}}));
  const std::string path = gltf.write(dir.file("nan.gltf"));
  expect_malformed(path, "scene-nan");
  const std::string message = load_failure(path).diagnostic().message;
  EXPECT_NE(message.find("vertex 1"), std::string::npos) << message;
  EXPECT_NE(message.find("mesh"), std::string::npos) << message;
}

TEST(SceneLoader, InfiniteAnimationKeyIsMalformed) {
  test::ScratchDir dir;
  Gltf gltf;
  const int node = gltf.add("nodes", {{"name", "n"}, {"mesh", gltf.mesh(kTriangle, {0, 1, 2})}});
  gltf.root(node);
  const float inf = std::numeric_limits<float>::infinity();
  gltf.add(
      "animations",
      {{"samplers",
        {{{"input", gltf.floats({0, 1}, "SCALAR", 1)},
          {"output", gltf.floats({0, 0, 0, inf, 0, 0}, "VEC3", 3)}}}},
       {"channels", {{{"sampler", 0}, {"target", {{"node", node}, {"path", "translation"}}}}}}});
  expect_malformed(gltf.write(dir.file("inf.gltf")), "scene-nan");
}

TEST(SceneLoader, SceneWithoutTrianglesIsEmpty) {
  test::ScratchDir dir;
  Gltf nothing;
  nothing.root(nothing.add("nodes", {{"name", "lonely"}}));
  expect_malformed(nothing.write(dir.file("nothing.gltf")), "scene-empty");

  Gltf points;
  const int accessor = points.floats(kTriangle, "VEC3", 3);
  const int mesh = points.add(
      "meshes", {{"primitives", {{{"attributes", {{"POSITION", accessor}}}, {"mode", 0}}}}});
  points.root(points.add("nodes", {{"name", "dots"}, {"mesh", mesh}}));
  expect_malformed(points.write(dir.file("points.gltf")), "scene-empty");
}

TEST(SceneLoader, TriangleCapCountsInstances) {
  test::ScratchDir dir;
  Gltf gltf;
  const int mesh = gltf.mesh(kTriangle, {0, 1, 2});
  gltf.root(gltf.add("nodes", {{"name", "a"}, {"mesh", mesh}}));
  gltf.root(gltf.add("nodes", {{"name", "b"}, {"mesh", mesh}}));
  const std::string path = gltf.write(dir.file("two.gltf"));
  LoadOptions options;
  options.max_triangles = 1;
  const Failure failure = load_failure(path, options);
  EXPECT_EQ(failure.diagnostic().code, "scene-too-large") << failure.what();
  options.max_triangles = 2;
  EXPECT_EQ(SceneFile::load(path, options).evaluate(0).meshes.size(), 2u);
}

TEST(SceneLoader, RandomBytesAreMalformed) {
  test::ScratchDir dir;
  std::mt19937 rng(7);
  for (const char* name : {"noise.gltf", "noise.glb", "noise.obj", "noise.ply", "noise.fbx"}) {
    std::string bytes(4096, '\0');
    for (char& c : bytes) c = char(rng());
    test::write_bytes(dir.file(name), bytes);
    const Failure failure = load_failure(dir.file(name));
    EXPECT_EQ(failure.exit_code(), ExitCode::malformed_input) << name << ": " << failure.what();
    EXPECT_EQ(failure.diagnostic().where.file, dir.file(name));
  }
  // Assimp's own reason is passed on.
  const std::string prefix = "Assimp cannot import it: ";
  const Failure failure = load_failure(dir.file("noise.glb"));
  EXPECT_EQ(failure.diagnostic().code, "scene-unreadable");
  EXPECT_EQ(failure.diagnostic().message.rfind(prefix, 0), 0u) << failure.what();
  EXPECT_GT(failure.diagnostic().message.size(), prefix.size() + 10) << failure.what();
}

TEST(SceneLoader, OnlyTheListedFormatsAreRead) {
  test::ScratchDir dir;
  // A valid OFF cube: Assimp reads it, inkpass does not pass it to Assimp's OFF parser.
  test::write_bytes(dir.file("cube.off"), "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  expect_malformed(dir.file("cube.off"), "scene-format");
  if (fs::exists(kModels / "Collada/duck.dae"))
    expect_malformed((kModels / "Collada/duck.dae").string(), "scene-format");
  EXPECT_NE(load_failure(dir.file("cube.off")).diagnostic().hint.find("glTF"), std::string::npos);
  // Nor under another name: only the OBJ reader is asked, and it finds no faces.
  fs::copy_file(dir.file("cube.off"), dir.file("cube.obj"));
  EXPECT_EQ(load_failure(dir.file("cube.obj")).exit_code(), ExitCode::malformed_input);
  // Upper-case extensions are fine.
  Gltf gltf;
  gltf.root(gltf.add("nodes", {{"name", "a"}, {"mesh", gltf.mesh(kTriangle, {0, 1, 2})}}));
  EXPECT_EQ(SceneFile::load(gltf.write(dir.file("UPPER.GLTF"))).evaluate(0).meshes.size(), 1u);
}

TEST(SceneLoader, PlyCountsBeyondTheFileSizeAreRejectedFast) {
  test::ScratchDir dir;
  const std::string header =
      "element vertex 1347917086\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
  test::write_bytes(dir.file("ascii.ply"),
                    "ply\nformat ascii 1.0\n" + header + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  expect_malformed(dir.file("ascii.ply"), "scene-truncated");
  test::write_bytes(dir.file("binary.ply"),
                    "ply\nformat binary_little_endian 1.0\n" + header + std::string(49, '\0'));
  expect_malformed(dir.file("binary.ply"), "scene-truncated");
  // The exact size still loads: 3 vertices of 3 floats, one face of a count and 3 ints.
  std::string body(36, '\0');
  const float one = 1;
  std::memcpy(&body[12], &one, 4);
  std::memcpy(&body[28], &one, 4);
  body += std::string(1, '\3');
  for (int32_t i : {0, 1, 2}) body.append(reinterpret_cast<const char*>(&i), 4);
  test::write_bytes(dir.file("exact.ply"),
                    "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float "
                    "x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar "
                    "int vertex_indices\nend_header\n" +
                        body);
  EXPECT_EQ(SceneFile::load(dir.file("exact.ply")).evaluate(0).meshes.size(), 1u);
}

// ---------------------------------------------------------------------------------------------
// Texture lookups

Texture checker_2x2() {
  // Top row: 0 and 1; bottom row: 2 and 3 (in every channel).
  Texture t;
  t.width = 2;
  t.height = 2;
  for (float value : {0.0f, 1.0f, 2.0f, 3.0f})
    t.rgba.insert(t.rgba.end(), {value, value, value, 1});
  return t;
}

TEST(Texture, TexelCentresAreExactAndVZeroIsTheBottom) {
  const Texture t = checker_2x2();
  EXPECT_EQ(t.sample_rgb({0.25f, 0.75f}).x, 0.0f);  // top left
  EXPECT_EQ(t.sample_rgb({0.75f, 0.75f}).x, 1.0f);
  EXPECT_EQ(t.sample_rgb({0.25f, 0.25f}).x, 2.0f);  // bottom left
  EXPECT_EQ(t.sample_rgb({0.75f, 0.25f}).x, 3.0f);
  EXPECT_FLOAT_EQ(t.sample_rgb({0.5f, 0.75f}).x, 0.5f);  // bilinear between centres
  EXPECT_FLOAT_EQ(t.sample_rgb({0.5f, 0.5f}).x, 1.5f);
}

TEST(Texture, WrapsAround) {
  const Texture t = checker_2x2();
  // u = 0 lies half-way between the last and the first texel of a row.
  EXPECT_FLOAT_EQ(t.sample_rgb({0.0f, 0.75f}).x, 0.5f);
  EXPECT_FLOAT_EQ(t.sample_rgb({1.0f, 0.75f}).x, 0.5f);
  for (float shift : {-3.0f, -1.0f, 1.0f, 5.0f}) {
    EXPECT_FLOAT_EQ(t.sample_rgb({0.25f + shift, 0.75f - shift}).x, 0.0f) << shift;
    EXPECT_FLOAT_EQ(t.sample_rgb({0.75f + shift, 0.25f + shift}).x, 3.0f) << shift;
  }
}

TEST(Texture, NonFiniteAndHugeUvsStayInRange) {
  const Texture t = checker_2x2();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  for (Vec2 uv : {Vec2{nan, 0.5f}, Vec2{0.5f, nan}, Vec2{inf, 0}, Vec2{0, -inf}})
    EXPECT_EQ(t.sample_rgb(uv).x, 0.0f) << uv.x << ", " << uv.y;  // texel 0
  for (Vec2 uv : {Vec2{1e30f, -1e30f}, Vec2{-1e-30f, 1e-30f}, Vec2{-3e38f, 3e38f},
                  Vec2{std::nextafter(0.0f, -1.0f), 0.999999f}}) {
    const float x = t.sample_rgb(uv).x;
    EXPECT_TRUE(x >= 0.0f && x <= 3.0f) << uv.x << ", " << uv.y << " -> " << x;
  }
  EXPECT_EQ(Texture{}.sample_rgb({0.5f, 0.5f}), (Vec3{1, 1, 1}));
}

TEST(Texture, FromMemoryMatchesTheFile) {
  test::ScratchDir dir;
  const std::string path = write_quad_png(dir.file("quad.png"));
  const std::string bytes = test::read_bytes(path);
  const Image from_file = io::read_image(path);
  const Image from_memory = io::read_image_from_memory(bytes.data(), bytes.size(), "mem.png");
  ASSERT_EQ(from_memory.width(), 2);
  ASSERT_EQ(from_memory.channels().size(), from_file.channels().size());
  for (const auto& channel : from_file.channels())
    for (int y = 0; y < 2; ++y)
      for (int x = 0; x < 2; ++x)
        EXPECT_EQ(from_memory.find(channel.name)->at(x, y), channel.plane.at(x, y));

  try {
    io::read_image_from_memory(bytes.data(), 40, "cut.png");  // a truncated PNG
    FAIL() << "no Failure";
  } catch (const Failure& failure) {
    EXPECT_EQ(failure.exit_code(), ExitCode::malformed_input);
    EXPECT_EQ(failure.diagnostic().where.file, "cut.png");
  }
  try {
    io::read_image_from_memory("GIF89a..", 8, "anim.gif");
    FAIL() << "no Failure";
  } catch (const Failure& failure) {
    EXPECT_EQ(failure.diagnostic().code, "image-format");
  }
}

// ---------------------------------------------------------------------------------------------
// Real files nobody here wrote

std::vector<fs::path> models_under(const fs::path& folder, std::vector<std::string> extensions) {
  std::vector<fs::path> found;
  for (const auto& entry : fs::recursive_directory_iterator(folder)) {
    if (!entry.is_regular_file()) continue;
    for (const auto& ext : extensions)
      if (entry.path().extension() == ext) found.push_back(entry.path());
  }
  std::sort(found.begin(), found.end());
  return found;
}

// A loaded model must be usable by the renderer as it is.
void expect_renderable(const Scene& scene, const std::string& name) {
  size_t triangles = 0;
  for (const auto& mesh : scene.meshes) {
    triangles += mesh.indices.size() / 3;
    EXPECT_EQ(mesh.normals.size(), mesh.positions.size()) << name;
    for (uint32_t i : mesh.indices) ASSERT_LT(i, mesh.positions.size()) << name;
    for (const Vec3& n : mesh.normals) ASSERT_NEAR(length(n), 1.0f, 1e-4f) << name;
    EXPECT_GE(mesh.material, 0) << name;
    EXPECT_LT(size_t(mesh.material), scene.materials.size()) << name;
  }
  EXPECT_GT(triangles, 0u) << name;
  EXPECT_TRUE(is_finite(scene.bounds_min) && is_finite(scene.bounds_max)) << name;
}

TEST(SceneLoaderModels, GltfObjPlyLoadOrFailCleanly) {
  if (!fs::is_directory(kModels))
    INKPASS_SKIP_OPTIONAL(kModels << " is absent (assimp-testmodels)");
  std::vector<fs::path> files = models_under(kModels / "glTF2", {".gltf", ".glb"});
  for (const auto& more :
       {models_under(kModels / "OBJ", {".obj"}), models_under(kModels / "PLY", {".ply"}),
        models_under(kModels / "FBX", {".fbx", ".FBX"})})
    files.insert(files.end(), more.begin(), more.end());
  ASSERT_GT(files.size(), 50u);

  // What fails, and why (assimp-testmodels 5.2.5~ds0-1). Each is malformed or has nothing
  // inkpass renders; none is a loader bug (every one was looked at):
  const std::string modes = "glTF2/glTF-Asset-Generator/Mesh_PrimitiveMode/Mesh_PrimitiveMode_";
  const std::map<std::string, std::string> expected_failures = {
      // The test suite's deliberately broken glTF files.
      {"glTF2/BoxWithInfinites-glTF-Binary/BoxWithInfinites.glb", "scene-nan"},  // Inf positions
      {"glTF2/IndexOutOfRange/AllIndicesOutOfRange.gltf", "scene-unreadable"},   // no face left
      {"glTF2/MissingBin/BoxTextured.gltf", "scene-unreadable"},         // its .bin is not there
      {"glTF2/RecursiveNodes/RecursiveNodes.gltf", "scene-unreadable"},  // a node is its child
      {"glTF2/SchemaFailures/sceneWrongType.gltf", "scene-unreadable"},
      {"glTF2/TestNoRootNode/NoScene.gltf", "scene-unreadable"},
      {"glTF2/TestNoRootNode/SceneWithoutNodes.gltf", "scene-empty"},
      {"glTF2/issue_3269/texcoord_crash.gltf", "scene-unreadable"},  // TEXCOORD_1 without _0
      {"glTF2/wrongTypes/badArray.gltf", "scene-unreadable"},
      {"glTF2/wrongTypes/badExtension.gltf", "scene-unreadable"},
      {"glTF2/wrongTypes/badNumber.gltf", "scene-unreadable"},
      {"glTF2/wrongTypes/badObject.gltf", "scene-unreadable"},
      {"glTF2/wrongTypes/badString.gltf", "scene-unreadable"},
      {"glTF2/wrongTypes/badUint.gltf", "scene-unreadable"},
      // Points and lines only: nothing to render.
      {modes + "00.gltf", "scene-empty"},  // points
      {modes + "01.gltf", "scene-empty"},  // lines
      {modes + "02.gltf", "scene-empty"},  // line loop
      {modes + "03.gltf", "scene-empty"},  // line strip
      {modes + "07.gltf", "scene-empty"},  // the same four, indexed
      {modes + "08.gltf", "scene-empty"},
      {modes + "09.gltf", "scene-empty"},
      {modes + "10.gltf", "scene-empty"},
      {"OBJ/point_cloud.obj", "scene-empty"},
      {"OBJ/testline.obj", "scene-empty"},
      {"OBJ/testpoints.obj", "scene-empty"},
      {"PLY/points.ply", "scene-empty"},
      {"PLY/issue623.ply", "scene-empty"},  // a vertex list with no face element
      // A point cloud cut short: 70051 vertices of 31 bytes declared, 2.2 vertices missing.
      {"PLY/pond.0.ply", "scene-truncated"},
      // UTF-16 text: Assimp 5.2.5's BaseImporter::ConvertToUTF8 converts it and drops the
      // result, so the OBJ reader sees no line it knows. An Assimp bug.
      {"OBJ/box_UTF16BE.obj", "scene-empty"},
      // A binary FBX whose tokenizer Assimp 5.2.5 rejects ("block offset is out of range"):
      // an Assimp limitation.
      {"FBX/transparentTest.fbx", "scene-unreadable"},
  };
  std::map<std::string, std::string> failures;
  for (const auto& file : files) {
    const std::string name = fs::relative(file, kModels).string();
    try {
      const SceneFile scene = SceneFile::load(file.string());
      expect_renderable(scene.evaluate(0), name);
      if (scene.animation_duration() > 0)
        expect_renderable(scene.evaluate(scene.animation_duration() * 0.5), name);
    } catch (const Failure& failure) {
      EXPECT_EQ(failure.exit_code(), ExitCode::malformed_input) << failure.what();
      EXPECT_EQ(failure.diagnostic().where.file, file.string()) << failure.what();
      failures[name] = failure.diagnostic().code;
      if (!expected_failures.count(name)) ADD_FAILURE() << "unexpected: " << failure.what();
    }
  }
  for (const auto& [name, code] : expected_failures) {
    if (!fs::exists(kModels / name)) continue;
    EXPECT_EQ(failures.count(name) ? failures[name] : "loads", code) << name;
  }
}

TEST(SceneLoaderModels, EveryInvalidModelIsAFailure) {
  if (!fs::is_directory(kModels / "invalid")) INKPASS_SKIP_OPTIONAL("no assimp-testmodels");
  size_t count = 0;
  for (const auto& entry : fs::directory_iterator(kModels / "invalid")) {
    if (!entry.is_regular_file() || entry.path().filename() == "readme.txt") continue;
    // Not malformed enough: a cube whose material is missing (Assimp's default serves) and
    // with one empty face line (skipped). It is a valid scene to inkpass.
    if (entry.path().filename() == "malformed2.obj") {
      expect_renderable(SceneFile::load(entry.path().string()).evaluate(0), "malformed2.obj");
      continue;
    }
    const Failure failure = load_failure(entry.path().string());
    EXPECT_EQ(failure.exit_code(), ExitCode::malformed_input) << entry.path();
    EXPECT_EQ(failure.diagnostic().where.file, entry.path().string()) << failure.what();
    ++count;
  }
  EXPECT_GT(count, 10u);
}

TEST(SceneLoaderModels, GlbEmbeddedTextureAndCamera) {
  const fs::path box = kModels / "glTF2/BoxTextured-glTF-Binary/BoxTextured.glb";
  const fs::path engine = kModels / "glTF2/2CylinderEngine-glTF-Binary/2CylinderEngine.glb";
  if (!fs::exists(box) || !fs::exists(engine)) INKPASS_SKIP_OPTIONAL("no assimp-testmodels");
  const Scene scene = SceneFile::load(box.string()).evaluate(0);
  ASSERT_EQ(scene.textures->size(), 1u);
  EXPECT_EQ((*scene.textures)[0].name, box.string() + "#embedded 0");
  EXPECT_GT((*scene.textures)[0].width, 0);
  EXPECT_TRUE(scene.warnings.empty());
  // Its camera states zfar 1e6 (not Assimp's default 100) and yfov 0.314346 at aspect 1.
  const Scene engine_scene = SceneFile::load(engine.string()).evaluate(0);
  ASSERT_EQ(engine_scene.cameras.size(), 1u);
  EXPECT_NEAR(engine_scene.cameras[0].vertical_fov, 0.314346f, 1e-6f);
  EXPECT_EQ(engine_scene.cameras[0].far_clip, 1e6f);
}

TEST(SceneLoaderModels, FbxCameraUsesTheFullHorizontalAngle) {
  const fs::path path = kModels / "FBX/global_settings.fbx";
  if (!fs::exists(path)) INKPASS_SKIP_OPTIONAL("no assimp-testmodels");
  const Scene scene = SceneFile::load(path.string()).evaluate(0);
  // Blender's default camera: 49.13 degrees across a 16:9 frame, 28.84 degrees high.
  const Camera& camera = named(scene.cameras, "Camera");
  EXPECT_NEAR(camera.vertical_fov, 2 * std::atan(std::tan(0.857556f / 2) * 9 / 16), 1e-4);
  // It looks at the scene (the default cube at the origin), not away from it.
  const Vec3 eye = camera.camera_to_world.transform_point({0, 0, 0});
  const Vec3 forward = camera.camera_to_world.transform_vector({0, 0, -1});
  const Vec3 to_centre = (scene.bounds_min + scene.bounds_max) * 0.5f - eye;
  EXPECT_GT(dot(forward, to_centre), 0.95f * length(to_centre));
}

TEST(SceneLoaderModels, ObjTexturesWithWindowsPaths) {
  const fs::path path = kModels / "OBJ/spider.obj";
  if (!fs::exists(path)) INKPASS_SKIP_OPTIONAL("no assimp-testmodels");
  const Scene scene = SceneFile::load(path.string()).evaluate(0);
  EXPECT_EQ(scene.textures->size(), 5u);  // named like ".\\wal67ar_small.jpg"
  // Its only warnings: the file's own zero-length normals ("vn 0 0 0", repaired).
  for (const auto& warning : scene.warnings)
    EXPECT_EQ(warning.code, "mesh-normals") << warning.format();
}

TEST(SceneLoaderModels, SampleStillLifeLoadsWithoutWarnings) {
  const std::string path = std::string(INKPASS_SOURCE_DIR) + "/samples/scenes/still_life.gltf";
  if (!fs::exists(path)) INKPASS_SKIP_OPTIONAL(path << " is absent");
  const Scene scene = SceneFile::load(path).evaluate(0);
  expect_renderable(scene, path);
  EXPECT_FALSE(scene.cameras.empty());
  EXPECT_FALSE(scene.lights.empty());
  for (const auto& warning : scene.warnings) ADD_FAILURE() << warning.format();
}

}  // namespace
}  // namespace inkpass::render

namespace inkpass::render {
namespace {

// Assimp drops glTF triangles whose indices are out of range without a word; the loader
// compares with the file's declared index counts and warns.
TEST(SceneLoaderModels, DroppedOutOfRangeTrianglesAreAWarning) {
  const std::string path = "/usr/share/assimp/models/glTF2/IndexOutOfRange/IndexOutOfRange.gltf";
  if (!std::filesystem::exists(path)) INKPASS_SKIP_OPTIONAL("assimp-testmodels is not installed");
  const Scene scene = SceneFile::load(path).evaluate(0);
  ASSERT_EQ(scene.warnings.size(), 1u);
  EXPECT_EQ(scene.warnings[0].code, "scene-index");
  EXPECT_EQ(scene.warnings[0].severity, Severity::warning);
  EXPECT_NE(scene.warnings[0].message.find("1 of 12 triangles"), std::string::npos)
      << scene.warnings[0].message;
}

}  // namespace
}  // namespace inkpass::render
