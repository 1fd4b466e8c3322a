#pragma once
// The AOV integrator: one multichannel image per frame with every layer the compositor
// reads (design.md, AOV channels), computed by ray casting the scene with Embree.

#include <cstdint>
#include <set>
#include <string>
#include <vector>

#include "core/aov.h"
#include "core/image.h"
#include "render/embree_scene.h"
#include "render/scene.h"

namespace inkpass::render {

// method.md §1 parameters, settable per scene (command line or override file).
struct LightingSettings {
  Vec3 ambient{0.08f, 0.08f, 0.08f};  // Lamb
  float shininess = 32.0f;            // m, the Blinn-Phong exponent
  float diffuse = 1.0f;               // Ldiff = light colour * diffuse
  float specular = 0.4f;              // Lspec = light colour * specular
  // k of DFO = min(k / r^2, 1); < 0: each light's own intensity (glTF candela), so a light's
  // full-strength radius is sqrt(intensity) scene units.
  float falloff_scale = -1.0f;
  bool shadows = true;
  // Shadow rays start from the hit point lifted onto the vertices' tangent planes (Hanika
  // 2021, "Hacking the Shadow Terminator", Ray Tracing Gems II ch. 4), so a smooth-shaded
  // low-poly mesh is not shadowed by its own flat facets along the terminator. Off: from the
  // flat triangle, as before (for comparison).
  bool terminator_offset = true;
};

// "beauty", "albedo", ..., as --aovs takes them; Failure(usage) naming the choices otherwise.
Aov parse_aov(const std::string& name);
const char* to_string(Aov aov);
std::set<Aov> default_aovs();  // all but light_components
// The "inkpass/aov/<layer>" header attributes stating each chosen AOV's space and no-hit value.
Metadata aov_descriptions(const std::set<Aov>& aovs);

struct RenderSettings {
  int width = 640;
  int height = 480;
  int samples_per_pixel = 1;  // stratified; 1 samples the pixel centre
  uint32_t seed = 0;
  int frame = 1;  // seeds the per-pixel generator, so frames differ but reruns do not
  std::set<Aov> aovs = default_aovs();
  LightingSettings lighting;
};

struct RenderStats {
  uint64_t primary_rays = 0;
  uint64_t shadow_rays = 0;
  uint64_t hull_rays = 0;
};

// Renders one frame into `out`, reusing its planes when it already has this frame's size and
// channels (a sequence then allocates, and page-faults, once: at 1080p with every AOV that
// was a third of the frame time). Every pixel of every channel is written. Output is
// identical for any thread count.
void render_frame(const RayScene& rays, const Camera& camera, const RenderSettings& settings,
                  Image& out, RenderStats* stats = nullptr);
Image render_frame(const RayScene& rays, const Camera& camera, const RenderSettings& settings,
                   RenderStats* stats = nullptr);

// The lights used: the scene's, or (when it has none) a key light from above the camera's
// left shoulder, so every file renders lit.
std::vector<Light> effective_lights(const Scene& scene, const Camera& camera);

// The EXR type and meaning of each AOV channel, for the writer and the header.
struct AovChannelInfo {
  std::string name;
  bool is_float = false;  // else half
  bool is_data = false;   // never colour-converted, never lossy
};
std::vector<AovChannelInfo> aov_channels(const std::set<Aov>& aovs);

}  // namespace inkpass::render
