#pragma once
// The renderer's scene, in world space at one instant: what scene_loader makes from a file
// (through Assimp) and what the Embree ray caster consumes. No Assimp or Embree types here.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/diagnostics.h"
#include "core/vec.h"

namespace inkpass::render {

struct Texture {
  std::string name;  // file path, or "<file>#embedded N" for textures inside the file
  int width = 0;
  int height = 0;
  std::vector<float> rgba;  // scene-linear, unpremultiplied, 4 floats per texel, rows top-down

  // Bilinear lookup with wrap-around (glTF's default REPEAT), texel centres at (i + 0.5) / size.
  // v = 0 is the BOTTOM row of the image (OpenGL's convention, which Assimp gives every format:
  // its glTF importer flips glTF's top-down v; see scene_loader.cpp). A non-finite uv returns
  // texel 0; an empty texture returns white.
  Vec3 sample_rgb(Vec2 uv) const;
};

struct Material {
  std::string name;
  Vec3 base_color{0.8f, 0.8f, 0.8f};  // scene-linear; multiplies the texture
  int base_color_texture = -1;        // index into Scene::textures, -1: none
};

struct Mesh {
  std::string name;             // the object name Cryptomatte hashes (node name)
  std::vector<Vec3> positions;  // world space
  // World space at the rest pose (the animation's time 0), one per position, for the Pref AOV
  // (Houdini's rest, Arnold's Pref: moves with the object); empty: the positions.
  std::vector<Vec3> rest_positions;
  std::vector<Vec3> normals;      // world space, unit length, one per position
  std::vector<Vec2> uvs;          // first UV set, one per position (v up: see Texture); empty: none
  std::vector<uint32_t> indices;  // triangles, 3 per face, all < positions.size()
  int material = 0;               // index into Scene::materials
  bool in_hull = true;            // drawn by the inverted-hull outline (hull.A)
  float hull_width = -1.0f;       // world units; < 0: not set (the render command picks one)
};

struct Camera {
  std::string name;
  // Camera space as glTF: looking down -Z, +Y up, +X right. Rigid: a scaled node's scale is
  // removed.
  Mat4 camera_to_world;
  float vertical_fov = 0.6911f;  // radians (39.6 degrees, Blender's 50 mm default)
  float near_clip = 0.0f;
  float far_clip = 0.0f;  // 0: none (Assimp invents 100 for glTF files that give none)
};

struct Light {
  enum class Type { point, spot, directional };
  Type type = Type::point;
  std::string name;
  Vec3 position;             // world (point, spot)
  Vec3 direction{0, 0, -1};  // world, unit: the way the light travels (spot, directional)
  Vec3 color{1, 1, 1};       // hue, max component 1
  float intensity = 1.0f;    // the file's intensity (Assimp folds it into the colour)
  float inner_cone = 0.0f;   // spot: half angles, radians
  float outer_cone = 0.7854f;
};

// World coordinates beyond this are refused when a scene is evaluated: single-precision ray
// tracing cannot resolve a pixel there, and Embree aborts on rays it finds invalid (issue 18:
// a camera or object moved or scaled by 1e20). 1e12 is 10^9 km in metres, 10^7 km in cm.
inline constexpr float kMaxSceneCoordinate = 1e12f;

struct Scene {
  std::vector<Mesh> meshes;
  std::vector<Material> materials;  // never empty: index 0 is the default grey
  // Shared: every evaluation of an animated file hands out the same decoded textures.
  std::shared_ptr<const std::vector<Texture>> textures = std::make_shared<std::vector<Texture>>();
  std::vector<Camera> cameras;  // in the file's node order, depth first: [0] is the default
  std::vector<Light> lights;
  Vec3 bounds_min, bounds_max;       // of all mesh positions
  std::vector<Diagnostic> warnings;  // recoverable problems (e.g. a missing texture)
};

}  // namespace inkpass::render
