#pragma once
// The AOV table (issue 11, "owned formats"): every AOV `inkpass render` writes, with its
// channels, storage type, meaning, no-hit value, the Read port it arrives on, and how golden
// tests compare it. The renderer's channel list and header attributes, Read's ports, Outline's
// background depth, design.md's AOV table (aov_markdown_table, checked by a test) and the
// renderer goldens' thresholds all come from here.

#include <array>
#include <cstddef>
#include <string>
#include <string_view>

namespace inkpass {

enum class Aov {
  beauty,
  albedo,
  light,
  light_components,
  depth,
  normal,
  position,
  rest_position,
  uv,
  uvd,
  id,
  hull
};

// Z where nothing is hit: far beyond any scene (render::kMaxSceneCoordinate is 1e12 for
// positions; depths that large do not occur in scenes a single-precision ray caster resolves).
inline constexpr float kNoHitDepth = 1e10f;
// Depths at or beyond this are "nothing hit" to the nodes that read Z: a tenth of kNoHitDepth,
// so that a depth stored as half (where 1e10 is +inf) or resampled still counts.
inline constexpr float kBackgroundDepth = kNoHitDepth / 10;

// How a golden test compares an AOV (tests/golden): its thresholds follow from this.
enum class AovComparison {
  colour,       // idiff-style fail / failpercent / hardfail on display-range values
  scene_units,  // float data: only rounding may differ
  half_vector,  // unit vectors stored as half: one ulp ~ 0.001
  derivative,   // small float numbers that libm's FMA paths move in the last bits
  exact,        // IDs: bit patterns
};

struct AovChannel {
  const char* file;              // the channel's name in the EXR ("N.X")
  const char* port;              // its name on Read's port ("X")
  const char* legacy = nullptr;  // the name earlier inkpass versions wrote, which Read takes
};

struct AovSpec {
  Aov aov;
  const char* name;     // as `render --aovs` takes it
  const char* layer;    // the key of its "inkpass/aov/<layer>" header attribute
  const char* meaning;  // that attribute, before "; no hit: <no_hit_text>"
  bool float_storage;   // float, else half
  bool data;            // never colour-converted, never lossy
  float no_hit;         // the value of every channel where nothing is hit
  const char* no_hit_text;
  AovComparison comparison;
  // Read's output port for it (nullptr: none), its doc, and a port channel that may be absent.
  const char* port;
  const char* port_doc;
  const char* optional_channel;
  // Channels in the order the renderer writes them. The id AOV's are Cryptomatte's
  // (render/cryptomatte.h: CryptoObject00..02 .R,G,B,A): only its first, the top-ranked ID, is
  // listed here, as the channel Read's `id` port gives.
  int channel_count;
  std::array<AovChannel, 9> channels;
  bool in_default_set;  // rendered when --aovs is not given
  // How many of the channels Read's port has (-1: all). The rest are written for other
  // tools: UV's A, the coverage, as Cycles writes it (Blender takes no 2-channel pass).
  int port_channel_count = -1;
};

// clang-format off
inline constexpr std::array<AovSpec, 12> kAovTable = {{
    {Aov::beauty, "beauty", "RGBA",
     "beauty = albedo * light, premultiplied, scene-linear Rec.709", false, false, 0, "0",
     AovComparison::colour, "beauty", "Beauty R,G,B(,A): premultiplied scene-linear colour.", "A",
     4, {{{"R", "R"}, {"G", "G"}, {"B", "B"}, {"A", "A"}}}, true},
    {Aov::albedo, "albedo", "albedo", "surface colour (material x texture), scene-linear", false,
     false, 0, "0", AovComparison::colour, "albedo", "Surface colour R,G,B (albedo.*).", nullptr,
     3, {{{"albedo.R", "R"}, {"albedo.G", "G"}, {"albedo.B", "B"}}}, true},
    {Aov::light, "light", "light", "Cbright of method.md 1 (Blinn-Phong, DFO, shadows, ambient)",
     false, false, 0, "0", AovComparison::colour, "light",
     "Cbright R,G,B (light.*), the lighting before surface colour (method.md 1).", nullptr,
     3, {{{"light.R", "R"}, {"light.G", "G"}, {"light.B", "B"}}}, true},
    {Aov::light_components, "light_components", "light_components",
     "light_diffuse + light_specular + light_ambient = light", false, false, 0, "0",
     AovComparison::colour, nullptr, nullptr, nullptr,
     9, {{{"light_diffuse.R", "R"}, {"light_diffuse.G", "G"}, {"light_diffuse.B", "B"},
          {"light_specular.R", "R"}, {"light_specular.G", "G"}, {"light_specular.B", "B"},
          {"light_ambient.R", "R"}, {"light_ambient.G", "G"}, {"light_ambient.B", "B"}}}, false},
    {Aov::depth, "depth", "Z",
     "camera-space planar depth along the view axis, closest sample", true, true, kNoHitDepth,
     "1e10", AovComparison::scene_units, "depth",
     "Camera-space depth Z; 1e10 where nothing was hit.", nullptr,
     1, {{{"Z", "Z"}}}, true},
    {Aov::normal, "normal", "N",
     "world-space unit shading normal facing the camera, closest sample", false, true, 0, "0",
     AovComparison::half_vector, "normal", "World-space normal X,Y,Z (N.*).", nullptr,
     3, {{{"N.X", "X"}, {"N.Y", "Y"}, {"N.Z", "Z"}}}, true},
    {Aov::position, "position", "P", "world-space position, closest sample", true, true, 0, "0",
     AovComparison::scene_units, "position", "World-space position X,Y,Z (P.*).", nullptr,
     3, {{{"P.X", "X"}, {"P.Y", "Y"}, {"P.Z", "Z"}}}, true},
    {Aov::rest_position, "pref", "Pref",
     "world-space position at the rest pose (animation time 0), moving with each object, closest "
     "sample", true, true, 0, "0", AovComparison::scene_units, "pref",
     "Rest position X,Y,Z (Pref.*): object-space Hatch's coordinates.", nullptr,
     3, {{{"Pref.X", "X"}, {"Pref.Y", "Y"}, {"Pref.Z", "Z"}}}, false},
    {Aov::uv, "uv", "UV", "first texture coordinates, closest sample; A: coverage", true, true,
     0, "0", AovComparison::scene_units, "uv", "Texture coordinates U,V (UV.U, UV.V).", nullptr,
     3, {{{"UV.U", "U"}, {"UV.V", "V"}, {"UV.A", "A"}}}, true, 2},
    {Aov::uvd, "uvd", "UVd",
     "UV change per pixel step in x and y (ray differentials): X dU/dx, Y dU/dy, Z dV/dx, "
     "W dV/dy", true, true, 0, "0", AovComparison::derivative, "uvd",
     "UV derivatives per pixel dUdx,dUdy,dVdx,dVdy (UVd.X,Y,Z,W).", nullptr,
     4, {{{"UVd.X", "dUdx", "UVd.dUdx"}, {"UVd.Y", "dUdy", "UVd.dUdy"},
          {"UVd.Z", "dVdx", "UVd.dVdx"}, {"UVd.W", "dVdy", "UVd.dVdy"}}}, true},
    {Aov::id, "id", "CryptoObject", "Cryptomatte 1.2 object IDs (node names), 6 ranks", true,
     true, 0, "0", AovComparison::exact, "id",
     "The top-ranked Cryptomatte object ID (as a float).", nullptr,
     1, {{{"CryptoObject00.R", "id"}}}, true},
    {Aov::hull, "hull", "hull", "inverted-hull outline coverage (method.md 4)", false, true, 0,
     "0", AovComparison::colour, "hull", "Inverted-hull outline mask A (hull.A).", nullptr,
     1, {{{"hull.A", "A"}}}, true},
}};
// clang-format on

// The table is in enum order: aov_spec(a) is a lookup, not a search.
constexpr const AovSpec& aov_spec(Aov aov) {
  return kAovTable[size_t(aov)];
}
static_assert([] {
  for (size_t i = 0; i < kAovTable.size(); ++i)
    if (size_t(kAovTable[i].aov) != i) return false;
  return true;
}());

// How a proxy (a frame computed at 1/s of its size, graph/proxy.h) makes one pixel of an
// AOV from the s x s block it covers. Colour and coverage average (an anti-aliased smaller
// frame). A closest-sample value takes the block's middle sample: a mix of two objects'
// depths, normals or IDs is neither's (and the no-hit depth would swamp any mean). A change
// per pixel step (UV derivatives) takes that sample times s: one proxy pixel is s steps.
enum class ProxySample { average, nearest, nearest_times_scale };
constexpr ProxySample proxy_sample(Aov aov) {
  switch (aov) {
    case Aov::beauty:
    case Aov::albedo:
    case Aov::light:
    case Aov::light_components:
    case Aov::hull:
      return ProxySample::average;
    case Aov::uvd:
      return ProxySample::nearest_times_scale;
    case Aov::depth:
    case Aov::normal:
    case Aov::position:
    case Aov::rest_position:
    case Aov::uv:
    case Aov::id:
      return ProxySample::nearest;
  }
  return ProxySample::average;
}

// The "inkpass/aov/<layer>" attribute's text: "<meaning>; no hit: <value>".
std::string aov_description(const AovSpec& spec);
// nullptr when `name` is no AOV's.
const AovSpec* find_aov(std::string_view name);
// How a proxy samples a channel of any file by its name: its AOV's way when it is one of
// inkpass's; else a colour channel (its last part R, G, B or A) averages and anything else
// (Blender's ViewLayer.Depth.Z, ViewLayer.CryptoObject00.r) takes the middle sample, since
// a mean of data is no value of it.
ProxySample proxy_sample_of_channel(std::string_view file_channel);
// The Markdown table of docs/design.md's "AOV channels" section.
std::string aov_markdown_table();

}  // namespace inkpass
