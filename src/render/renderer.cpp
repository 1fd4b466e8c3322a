// The AOV integrator. Per pixel, N stratified samples (a per-pixel seeded generator):
// colour AOVs (beauty, albedo, light, hull) are box-filtered over the samples; data AOVs
// (Z, N, P, UV, UVd) come from the sample closest to the camera, never averaged across an
// edge. Lighting is method.md §1 (render/shading.h). Rays go in packets of 16: one sample
// of each pixel of a 4x4 block.

#include "render/renderer.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <limits>
#include <optional>

#include "core/diagnostics.h"
#include "core/parallel.h"
#include "render/camera.h"
#include "render/cryptomatte.h"
#include "render/shading.h"

namespace inkpass::render {

namespace {
constexpr float kNoHitDepth = 1e10f;  // design.md: Z where nothing is hit
constexpr int kBlock = 4;             // 4x4 pixels: one 16-ray packet per sample index

struct AovInfo {
  Aov aov;
  const char* name;     // as --aovs takes it
  const char* layer;    // the key of its "inkpass/aov/..." header attribute
  const char* meaning;  // that attribute: space and no-hit value
};
const AovInfo kAovs[] = {
    {Aov::beauty, "beauty", "RGBA",
     "beauty = albedo * light, premultiplied, scene-linear Rec.709; no hit: 0"},
    {Aov::albedo, "albedo", "albedo",
     "surface colour (material x texture), scene-linear; no hit: 0"},
    {Aov::light, "light", "light",
     "Cbright of method.md 1 (Blinn-Phong, DFO, shadows, ambient); no hit: 0"},
    {Aov::light_components, "light_components", "light_components",
     "light_diffuse + light_specular + light_ambient = light; no hit: 0"},
    {Aov::depth, "depth", "Z",
     "camera-space planar depth along the view axis, closest sample; no hit: 1e10"},
    {Aov::normal, "normal", "N",
     "world-space unit shading normal facing the camera, closest sample; no hit: 0"},
    {Aov::position, "position", "P", "world-space position, closest sample; no hit: 0"},
    {Aov::uv, "uv", "UV", "first texture coordinates, closest sample; no hit: 0"},
    {Aov::uvd, "uvd", "UVd", "UV change per pixel step in x and y (ray differentials); no hit: 0"},
    {Aov::id, "id", "CryptoObject", "Cryptomatte 1.2 object IDs (node names), 6 ranks; no hit: 0"},
    {Aov::hull, "hull", "hull", "inverted-hull outline coverage (method.md 4); no hit: 0"}};

// PCG32 (O'Neill): small, fast, and the same stream on every platform.
struct Pcg32 {
  uint64_t state = 0;
  Pcg32() = default;
  explicit Pcg32(uint64_t seed) : state(seed * 6364136223846793005ull + 1442695040888963407ull) {}
  uint32_t next() {
    const uint64_t old = state;
    state = old * 6364136223846793005ull + 1442695040888963407ull;
    const uint32_t xorshifted = uint32_t(((old >> 18u) ^ old) >> 27u);
    const uint32_t rot = uint32_t(old >> 59u);
    return (xorshifted >> rot) | (xorshifted << ((32 - rot) & 31));
  }
  float uniform() { return float(next() >> 8) * (1.0f / 16777216.0f); }  // [0, 1)
};

uint64_t pixel_seed(uint32_t seed, int frame, int x, int y) {
  uint64_t h = 0x9e3779b97f4a7c15ull ^ seed;
  for (uint64_t v : {uint64_t(uint32_t(frame)), uint64_t(uint32_t(x)), uint64_t(uint32_t(y))}) {
    h ^= v + 0x9e3779b97f4a7c15ull + (h << 6) + (h >> 2);
    h *= 0xff51afd7ed558ccdull;
    h ^= h >> 33;
  }
  return h;
}

// Everything the shading of one primary hit produces.
struct Shaded {
  Vec3 albedo, light, diffuse, specular;
  Vec3 position, normal;  // no hit: 0 (design.md, AOV channels)
  Vec2 uv;
  std::array<float, 4> uvd{};  // dU/dx, dU/dy, dV/dx, dV/dy
  float depth = kNoHitDepth;
};

struct Interp {
  Vec3 position, normal, facing_normal;  // facing_normal: geometric, towards the viewer
  Vec2 uv;
  bool has_uv = false;
};

Vec2 lerp_uv(const Mesh& m, const uint32_t* t, float b0, float b1, float b2) {
  const Vec2 a = m.uvs[t[0]], b = m.uvs[t[1]], c = m.uvs[t[2]];
  return {a.x * b0 + b.x * b1 + c.x * b2, a.y * b0 + b.y * b1 + c.y * b2};
}

// Barycentrics of a point on the triangle's plane (may lie outside: extrapolated).
std::array<float, 3> barycentrics(Vec3 p, Vec3 a, Vec3 b, Vec3 c) {
  const Vec3 e0 = b - a, e1 = c - a, d = p - a;
  const float d00 = dot(e0, e0), d01 = dot(e0, e1), d11 = dot(e1, e1);
  const float d20 = dot(d, e0), d21 = dot(d, e1);
  const float denom = d00 * d11 - d01 * d01;
  if (std::abs(denom) < 1e-30f) return {1, 0, 0};
  const float v = (d11 * d20 - d01 * d21) / denom;
  const float w = (d00 * d21 - d01 * d20) / denom;
  return {1 - v - w, v, w};
}

}  // namespace

Aov parse_aov(const std::string& name) {
  for (const auto& info : kAovs)
    if (name == info.name) return info.aov;
  std::string all;
  for (const auto& info : kAovs) all += std::string(all.empty() ? "" : ", ") + info.name;
  fail_usage("aov-unknown", "unknown AOV '" + name + "'", "choose from " + all);
}

const char* to_string(Aov aov) {
  for (const auto& info : kAovs)
    if (info.aov == aov) return info.name;
  return "?";
}

std::set<Aov> default_aovs() {
  std::set<Aov> all;
  for (const auto& info : kAovs)
    if (info.aov != Aov::light_components) all.insert(info.aov);
  return all;
}

Metadata aov_descriptions(const std::set<Aov>& aovs) {
  Metadata md;
  for (const auto& info : kAovs)
    if (aovs.count(info.aov))
      md[std::string("inkpass/aov/") + info.layer] = std::string(info.meaning);
  return md;
}

std::vector<AovChannelInfo> aov_channels(const std::set<Aov>& aovs) {
  std::vector<AovChannelInfo> out;
  auto add = [&](std::initializer_list<const char*> names, bool is_float, bool is_data) {
    for (const char* n : names) out.push_back({n, is_float, is_data});
  };
  if (aovs.count(Aov::beauty)) add({"R", "G", "B", "A"}, false, false);
  if (aovs.count(Aov::albedo)) add({"albedo.R", "albedo.G", "albedo.B"}, false, false);
  if (aovs.count(Aov::light)) add({"light.R", "light.G", "light.B"}, false, false);
  if (aovs.count(Aov::light_components)) {
    add({"light_diffuse.R", "light_diffuse.G", "light_diffuse.B"}, false, false);
    add({"light_specular.R", "light_specular.G", "light_specular.B"}, false, false);
    add({"light_ambient.R", "light_ambient.G", "light_ambient.B"}, false, false);
  }
  if (aovs.count(Aov::depth)) add({"Z"}, true, true);
  if (aovs.count(Aov::normal)) add({"N.X", "N.Y", "N.Z"}, false, true);
  if (aovs.count(Aov::position)) add({"P.X", "P.Y", "P.Z"}, true, true);
  if (aovs.count(Aov::uv)) add({"UV.U", "UV.V"}, true, true);
  if (aovs.count(Aov::uvd)) add({"UVd.dUdx", "UVd.dUdy", "UVd.dVdx", "UVd.dVdy"}, true, true);
  if (aovs.count(Aov::hull)) add({"hull.A"}, false, true);
  // Cryptomatte IDs are bit patterns: float, and never lossy.
  if (aovs.count(Aov::id))
    for (const auto& name : cryptomatte_channel_names(CryptomatteLayers{}))
      out.push_back({name, true, true});
  return out;
}

std::vector<Light> effective_lights(const Scene& scene, const Camera& camera) {
  if (!scene.lights.empty()) return scene.lights;
  const CameraFrame f = camera_frame(camera);
  Light key;
  key.type = Light::Type::directional;
  key.name = "default key";
  // From above, behind and to the left of the camera: the classic three-quarter key.
  key.direction = normalize(f.right * 0.6f - f.up * 1.0f + f.forward * 0.5f);
  key.color = {1, 1, 1};
  key.intensity = 1;
  return {key};
}

Image render_frame(const RayScene& rays, const Camera& camera, const RenderSettings& settings,
                   RenderStats* stats) {
  Image out;
  render_frame(rays, camera, settings, out, stats);
  return out;
}

void render_frame(const RayScene& rays, const Camera& camera, const RenderSettings& settings,
                  Image& image, RenderStats* stats) {
  const Scene& scene = rays.scene();
  const int width = settings.width, height = settings.height;
  const int spp = std::max(settings.samples_per_pixel, 1);
  const CameraFrame frame = camera_frame(camera, width, height);
  const std::vector<Light> lights = effective_lights(scene, camera);
  const LightingSettings& L = settings.lighting;
  const float scene_size = std::max(length(scene.bounds_max - scene.bounds_min), 1e-3f);
  const float ray_epsilon = 1e-4f * scene_size;

  const bool want_id = settings.aovs.count(Aov::id) > 0;
  std::vector<std::string> names;
  for (const auto& c : aov_channels(settings.aovs)) names.push_back(c.name);
  if (image.width() != width || image.height() != height || image.channel_names() != names) {
    image = Image(width, height);
    std::set<Aov> plain = settings.aovs;
    plain.erase(Aov::id);  // Cryptomatte adds its own channels
    for (const auto& c : aov_channels(plain)) image.add_channel(c.name);
    if (want_id) add_cryptomatte_channels(image, CryptomatteLayers{});
  }
  std::optional<CryptomatteChannels> crypto;
  std::vector<float> mesh_ids;
  image.metadata().clear();
  if (want_id) {
    crypto.emplace(image, CryptomatteLayers{});
    std::vector<std::string> objects;
    for (const Mesh& m : scene.meshes) {
      mesh_ids.push_back(cryptomatte_id(m.name));
      objects.push_back(m.name);
    }
    image.metadata() = cryptomatte_metadata(CryptomatteLayers{}, objects);
  }
  auto plane = [&](const char* name) { return image.find(name); };
  Plane *R = plane("R"), *G = plane("G"), *B = plane("B"), *A = plane("A");
  Plane* alb[3] = {plane("albedo.R"), plane("albedo.G"), plane("albedo.B")};
  Plane* lit[3] = {plane("light.R"), plane("light.G"), plane("light.B")};
  Plane* dif[3] = {plane("light_diffuse.R"), plane("light_diffuse.G"), plane("light_diffuse.B")};
  Plane* spe[3] = {plane("light_specular.R"), plane("light_specular.G"), plane("light_specular.B")};
  Plane* amb[3] = {plane("light_ambient.R"), plane("light_ambient.G"), plane("light_ambient.B")};
  Plane *Z = plane("Z"), *NX = plane("N.X"), *NY = plane("N.Y"), *NZ = plane("N.Z");
  Plane *PX = plane("P.X"), *PY = plane("P.Y"), *PZ = plane("P.Z");
  Plane *U = plane("UV.U"), *V = plane("UV.V");
  Plane* UVD[4] = {plane("UVd.dUdx"), plane("UVd.dUdy"), plane("UVd.dVdx"), plane("UVd.dVdy")};
  Plane* HULL = plane("hull.A");
  const bool want_hull = HULL != nullptr;
  const bool want_uvd = UVD[0] != nullptr;

  // Sample grid: gx by gy strata covering the pixel; sample s is in cell (s % gx, s / gx).
  const int gx = int(std::ceil(std::sqrt(double(spp))));
  const int gy = (spp + gx - 1) / gx;

  std::atomic<uint64_t> n_primary{0}, n_shadow{0}, n_hull{0};
  const int block_rows = (height + kBlock - 1) / kBlock;
  parallel_rows(0, block_rows, 4, [&](int by0, int by1) {
    uint64_t local_primary = 0, local_shadow = 0, local_hull = 0;
    std::array<CryptomattePixel, 16> ids;
    for (int by = by0; by < by1; ++by) {
      for (int bx = 0; bx * kBlock < width; ++bx) {
        // Pixels of this block, their generators and their accumulators.
        int px[16], py[16], count = 0;
        for (int j = 0; j < kBlock; ++j)
          for (int i = 0; i < kBlock; ++i) {
            const int x = bx * kBlock + i, y = by * kBlock + j;
            if (x < width && y < height) {
              px[count] = x;
              py[count] = y;
              ++count;
            }
          }
        std::array<Pcg32, 16> rng;
        for (int k = 0; k < count; ++k)
          rng[size_t(k)] = Pcg32(pixel_seed(settings.seed, settings.frame, px[k], py[k]));
        struct Accum {
          Vec3 beauty, albedo, light, diffuse, specular;
          float coverage = 0, hull = 0;
          float closest = std::numeric_limits<float>::infinity();
          Shaded nearest;
        };
        std::array<Accum, 16> acc{};
        for (auto& p : ids) p.clear();

        for (int s = 0; s < spp; ++s) {
          Ray primary[16];
          for (int k = 0; k < count; ++k) {
            float ox = 0.5f, oy = 0.5f;
            if (spp > 1) {
              ox = (float(s % gx) + rng[size_t(k)].uniform()) / float(gx);
              oy = (float(s / gx) + rng[size_t(k)].uniform()) / float(gy);
            }
            primary[k] = {frame.origin, frame.direction(float(px[k]) + ox, float(py[k]) + oy), 0,
                          std::numeric_limits<float>::infinity()};
          }
          SurfaceHit hits[16];
          rays.intersect(primary, count, hits);
          local_primary += uint64_t(count);

          float hull_t[16];
          if (want_hull) {
            rays.hull_back_faces(primary, count, hull_t);
            local_hull += uint64_t(count);
          }

          // Shade the hits: interpolate, then one shadow packet per light.
          Interp it[16];
          Shaded sh[16];
          for (int k = 0; k < count; ++k) {
            if (!hits[k].hit) continue;
            const Mesh& mesh = scene.meshes[hits[k].mesh];
            const uint32_t* tri = &mesh.indices[size_t(hits[k].triangle) * 3];
            const float b1 = hits[k].u, b2 = hits[k].v, b0 = 1 - b1 - b2;
            const Vec3 dir = primary[k].direction;
            Interp& in = it[k];
            in.position = frame.origin + dir * hits[k].t;
            in.normal = normalize(mesh.normals[tri[0]] * b0 + mesh.normals[tri[1]] * b1 +
                                  mesh.normals[tri[2]] * b2);
            Vec3 ng = normalize(hits[k].geometric_normal);
            if (dot(ng, in.normal) < 0) ng = -ng;  // outward, as the vertex normals say
            if (dot(ng, dir) > 0) {                // seen from behind: shade the back side
              ng = -ng;
              in.normal = -in.normal;
            }
            in.facing_normal = ng;
            in.has_uv = !mesh.uvs.empty();
            if (in.has_uv) in.uv = lerp_uv(mesh, tri, b0, b1, b2);

            Shaded& out = sh[k];
            out.position = in.position;
            out.normal = in.normal;
            out.uv = in.uv;
            out.depth = dot(in.position - frame.origin, frame.forward);
            const Material& mat = scene.materials[size_t(mesh.material)];
            out.albedo = mat.base_color;
            if (mat.base_color_texture >= 0 && in.has_uv)
              out.albedo =
                  out.albedo * (*scene.textures)[size_t(mat.base_color_texture)].sample_rgb(in.uv);
            if (want_uvd && in.has_uv) {
              // Ray differentials: where the next pixel's rays meet this triangle's plane.
              const Vec3 a = mesh.positions[tri[0]], b = mesh.positions[tri[1]],
                         c = mesh.positions[tri[2]];
              const float pxf = float(px[k]) + 0.5f, pyf = float(py[k]) + 0.5f;
              const Vec3 dirs[2] = {frame.direction(pxf + 1, pyf), frame.direction(pxf, pyf + 1)};
              for (int d = 0; d < 2; ++d) {
                const float denom = dot(dirs[d], ng);
                if (std::abs(denom) < 1e-12f) continue;
                const float t = dot(in.position - frame.origin, ng) / denom;
                const auto w = barycentrics(frame.origin + dirs[d] * t, a, b, c);
                const Vec2 uv2 = lerp_uv(mesh, tri, w[0], w[1], w[2]);
                out.uvd[size_t(d)] = uv2.x - in.uv.x;      // dU/dx, dU/dy
                out.uvd[size_t(2 + d)] = uv2.y - in.uv.y;  // dV/dx, dV/dy
              }
            }
            out.light = L.ambient;
          }
          for (const Light& light : lights) {
            Ray shadow[16];
            float falloff[16], spot[16];
            Vec3 to_light[16];
            for (int k = 0; k < count; ++k) {
              falloff[k] = 0;
              if (!hits[k].hit) {
                shadow[k] = {frame.origin, frame.forward, 0, -1};  // empty: t_far < t_near
                continue;
              }
              const Vec3 origin = it[k].position + it[k].facing_normal * ray_epsilon;
              float t_far;
              if (light.type == Light::Type::directional) {
                to_light[k] = -light.direction;
                falloff[k] = std::min(light.intensity, 1.0f);
                t_far = std::numeric_limits<float>::infinity();
                spot[k] = 1;
              } else {
                const Vec3 d = light.position - it[k].position;
                const float r2 = dot(d, d);
                to_light[k] = normalize(d);
                const float k_scale = L.falloff_scale >= 0 ? L.falloff_scale : light.intensity;
                falloff[k] = distance_falloff(k_scale, r2);
                t_far = std::sqrt(r2) * (1 - 1e-4f);
                spot[k] = light.type == Light::Type::spot
                              ? spot_factor(dot(-to_light[k], light.direction), light.inner_cone,
                                            light.outer_cone)
                              : 1.0f;
              }
              shadow[k] = {origin, to_light[k], 0, t_far};
            }
            bool blocked[16] = {};
            if (L.shadows) {
              rays.occluded(shadow, count, blocked);
              for (int k = 0; k < count; ++k) local_shadow += hits[k].hit ? 1 : 0;
            }
            for (int k = 0; k < count; ++k) {
              if (!hits[k].hit || blocked[k] || falloff[k] * spot[k] <= 0) continue;
              const Vec3 view = -normalize(primary[k].direction);
              const Lit l = blinn_phong(it[k].normal, to_light[k], view, L.shininess);
              const float w = falloff[k] * spot[k];
              const Vec3 d = light.color * (L.diffuse * l.diffuse * w);
              const Vec3 sp = light.color * (L.specular * l.specular * w);
              sh[k].diffuse += d;
              sh[k].specular += sp;
              sh[k].light += d + sp;
            }
          }
          for (int k = 0; k < count; ++k) {
            Accum& a = acc[size_t(k)];
            const bool hit = hits[k].hit;
            if (want_hull && hull_t[k] < (hit ? hits[k].t : std::numeric_limits<float>::infinity()))
              a.hull += 1;
            if (!hit) continue;
            if (want_id) ids[size_t(k)].add(mesh_ids[hits[k].mesh], 1.0f / float(spp));
            a.coverage += 1;
            a.beauty += sh[k].albedo * sh[k].light;
            a.albedo += sh[k].albedo;
            a.light += sh[k].light;
            a.diffuse += sh[k].diffuse;
            a.specular += sh[k].specular;
            if (hits[k].t < a.closest) {
              a.closest = hits[k].t;
              a.nearest = sh[k];
            }
          }
        }

        const float inv = 1.0f / float(spp);
        for (int k = 0; k < count; ++k) {
          const Accum& a = acc[size_t(k)];
          const int x = px[k], y = py[k];
          auto put3 = [&](Plane* const* p, Vec3 v) {
            if (!p[0]) return;
            p[0]->at(x, y) = v.x * inv;
            p[1]->at(x, y) = v.y * inv;
            p[2]->at(x, y) = v.z * inv;
          };
          if (R) {
            R->at(x, y) = a.beauty.x * inv;
            G->at(x, y) = a.beauty.y * inv;
            B->at(x, y) = a.beauty.z * inv;
            A->at(x, y) = a.coverage * inv;
          }
          put3(alb, a.albedo);
          put3(lit, a.light);
          put3(dif, a.diffuse);
          put3(spe, a.specular);
          put3(amb, L.ambient * a.coverage);
          if (HULL) HULL->at(x, y) = a.hull * inv;
          if (want_id) write_cryptomatte_pixel(*crypto, x, y, ids[size_t(k)]);
          const Shaded& n = a.nearest;  // no hit: the no-hit values (Shaded's defaults)
          if (Z) Z->at(x, y) = n.depth;
          if (NX) {
            NX->at(x, y) = n.normal.x;
            NY->at(x, y) = n.normal.y;
            NZ->at(x, y) = n.normal.z;
          }
          if (PX) {
            PX->at(x, y) = n.position.x;
            PY->at(x, y) = n.position.y;
            PZ->at(x, y) = n.position.z;
          }
          if (U) {
            U->at(x, y) = n.uv.x;
            V->at(x, y) = n.uv.y;
          }
          if (UVD[0])
            for (int d = 0; d < 4; ++d) UVD[d]->at(x, y) = n.uvd[size_t(d)];
        }
      }
    }
    n_primary += local_primary;
    n_shadow += local_shadow;
    n_hull += local_hull;
  });
  if (stats) {
    stats->primary_rays = n_primary;
    stats->shadow_rays = n_shadow;
    stats->hull_rays = n_hull;
  }
}

}  // namespace inkpass::render
