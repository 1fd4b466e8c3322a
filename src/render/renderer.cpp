// The AOV integrator. Per pixel, N stratified samples (a per-pixel seeded generator):
// colour AOVs (beauty, albedo, light, hull) are box-filtered over the samples; data AOVs
// (Z, N, P, UV, UVd) come from the sample closest to the camera, never averaged across an
// edge. Lighting is method.md §1 (render/shading.h). Rays go in packets of 16: one sample
// of each pixel of a 4x4 block; four blocks make a 16x4 tile, buffered and then streamed to
// the planes. TBB tasks take strips of 4 tile rows (16 pixel rows).

#include "render/renderer.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <limits>

#if defined(__SSE2__)
#include <immintrin.h>
#endif

#include "core/diagnostics.h"
#include "core/parallel.h"
#include "render/camera.h"
#include "render/cryptomatte.h"
#include "render/shading.h"

namespace inkpass::render {

namespace {
constexpr int kBlock = 4;  // 4x4 pixels: one 16-ray packet per sample index
// A tile is four blocks side by side, 16x4 pixels: each of its rows is one 64-byte line of a
// plane (rows are 64-byte aligned), written whole from a tile buffer. Writing each block's
// pixels straight into the 36 planes cost 16-byte pieces of 144 lines per block, each line
// read from memory before it was written.
constexpr int kTileWidth = 4 * kBlock;
constexpr int kTileArea = kTileWidth * kBlock;

// The tile buffer's slots, one per output channel in the AOV table's order (core/aov.h),
// then the Cryptomatte channels.
constexpr int first_slot(Aov aov) {
  int slot = 0;
  for (const AovSpec& spec : kAovTable) {
    if (spec.aov == aov) return slot;
    if (spec.aov != Aov::id) slot += spec.channel_count;
  }
  return slot;
}
enum Slot : int {
  kBeauty = first_slot(Aov::beauty),  // R, G, B, A
  kAlbedo = first_slot(Aov::albedo),
  kLight = first_slot(Aov::light),
  kDiffuse = first_slot(Aov::light_components),
  kSpecular = kDiffuse + 3,
  kAmbient = kDiffuse + 6,
  kDepth = first_slot(Aov::depth),
  kNormal = first_slot(Aov::normal),
  kPosition = first_slot(Aov::position),
  kRestPosition = first_slot(Aov::rest_position),
  kUv = first_slot(Aov::uv),
  kUvd = first_slot(Aov::uvd),
  kHull = first_slot(Aov::hull),
  kCrypto = first_slot(Aov::hull) + 1
};
static_assert(kHull == kCrypto - 1 && aov_spec(Aov::hull).aov == kAovTable.back().aov,
              "hull is the table's last AOV: the Cryptomatte slots follow it");
// The channel of each slot below kCrypto.
constexpr std::array<const char*, kCrypto> kSlotChannels = [] {
  std::array<const char*, kCrypto> names{};
  for (const AovSpec& spec : kAovTable)
    if (spec.aov != Aov::id)
      for (int c = 0; c < spec.channel_count; ++c)
        names[size_t(first_slot(spec.aov) + c)] = spec.channels[size_t(c)].file;
  return names;
}();

// Copies a tile to the planes that exist. A whole aligned row is one cache line and goes as
// non-temporal stores: the renderer never reads the planes back, and an ordinary store would
// first fetch the line from memory (300 MB of planes at 1080p with every AOV).
void flush_tile(const std::vector<Plane*>& planes, const float* tile, int x0, int y0, int w,
                int h) {
  for (size_t s = 0; s < planes.size(); ++s) {
    Plane* plane = planes[s];
    if (!plane) continue;
    for (int j = 0; j < h; ++j) {
      const float* src = tile + s * kTileArea + size_t(j) * kTileWidth;
      float* dst = plane->row(y0 + j) + x0;
#if defined(__SSE2__)
      if (w == kTileWidth && reinterpret_cast<uintptr_t>(dst) % 16 == 0) {
        for (int i = 0; i < kTileWidth; i += 4) _mm_stream_ps(dst + i, _mm_loadu_ps(src + i));
        continue;
      }
#endif
      std::copy(src, src + w, dst);
    }
  }
}

// Non-temporal stores are weakly ordered: fence them before the task that made them ends,
// so whoever reads the image after the parallel loop sees them.
void finish_streaming_stores() {
#if defined(__SSE2__)
  _mm_sfence();
#endif
}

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
  Vec3 rest_position;     // Pref
  Vec2 uv;
  std::array<float, 4> uvd{};  // dU/dx, dU/dy, dV/dx, dV/dy
  float depth = kNoHitDepth;
};

struct Interp {
  Vec3 position, normal, facing_normal;  // facing_normal: geometric, towards the viewer
  Vec3 shadow_origin;                    // where shadow rays start (before the epsilon)
  Vec2 uv;
  bool has_uv = false;
};

// Hanika's shadow-terminator offset: the hit point p (barycentrics w) projected onto the
// tangent plane of each vertex i it lies below, p_i' = p - min(0, (p - v_i) . n_i) n_i, and
// those interpolated: p' = sum_i w_i p_i'. On a flat-shaded triangle (n_i = its normal)
// p' = p; on a smooth-shaded one p' rises towards the surface the normals describe, which
// the neighbouring facets no longer cut. `side` is -1 when the back side is shaded.
Vec3 lifted_to_vertex_tangent_planes(const Mesh& m, const uint32_t* t, std::array<float, 3> w,
                                     Vec3 p, float side) {
  Vec3 lifted = p;
  for (int i = 0; i < 3; ++i) {
    const Vec3 n = m.normals[t[i]] * side;
    const float below = std::min(0.0f, dot(p - m.positions[t[i]], n));
    lifted = lifted - n * (w[size_t(i)] * below);
  }
  return lifted;
}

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
  if (const AovSpec* spec = find_aov(name)) return spec->aov;
  std::string all;
  for (const auto& spec : kAovTable) all += std::string(all.empty() ? "" : ", ") + spec.name;
  fail_usage("aov-unknown", "unknown AOV '" + name + "'", "choose from " + all);
}

const char* to_string(Aov aov) {
  return aov_spec(aov).name;
}

std::set<Aov> default_aovs() {
  std::set<Aov> all;
  for (const auto& spec : kAovTable)
    if (spec.in_default_set) all.insert(spec.aov);
  return all;
}

Metadata aov_descriptions(const std::set<Aov>& aovs) {
  Metadata md;
  for (const Aov aov : aovs)
    md[std::string("inkpass/aov/") + aov_spec(aov).layer] = aov_description(aov_spec(aov));
  return md;
}

std::vector<AovChannelInfo> aov_channels(const std::set<Aov>& aovs) {
  std::vector<AovChannelInfo> out;
  for (const AovSpec& spec : kAovTable) {
    if (spec.aov == Aov::id || !aovs.count(spec.aov)) continue;
    for (int c = 0; c < spec.channel_count; ++c)
      out.push_back({spec.channels[size_t(c)].file, spec.float_storage, spec.data});
  }
  // Cryptomatte's IDs last: bit patterns, so float, and never lossy.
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
  const CryptomatteLayers crypto_layers;
  std::vector<float> mesh_ids;
  image.metadata().clear();
  if (want_id) {
    std::vector<std::string> objects;
    for (const Mesh& m : scene.meshes) {
      mesh_ids.push_back(cryptomatte_id(m.name));
      objects.push_back(m.name);
    }
    image.metadata() = cryptomatte_metadata(crypto_layers, objects);
  }
  // One plane per tile slot; nullptr where the AOV is not rendered.
  std::vector<Plane*> slot_planes;
  for (const char* name : kSlotChannels) slot_planes.push_back(image.find(name));
  if (want_id)
    for (const std::string& name : cryptomatte_channel_names(crypto_layers))
      slot_planes.push_back(&image.plane(name));
  const int n_slots = int(slot_planes.size());
  const bool want_hull = slot_planes[kHull] != nullptr;
  const bool want_uvd = slot_planes[kUvd] != nullptr;

  // Sample grid: gx by gy strata covering the pixel; sample s is in cell (s % gx, s / gx).
  const int gx = int(std::ceil(std::sqrt(double(spp))));
  const int gy = (spp + gx - 1) / gx;

  std::atomic<uint64_t> n_primary{0}, n_shadow{0}, n_hull{0};
  const int block_rows = (height + kBlock - 1) / kBlock;
  parallel_rows(0, block_rows, 4, [&](int by0, int by1) {
    uint64_t local_primary = 0, local_shadow = 0, local_hull = 0;
    std::array<CryptomattePixel, 16> ids;
    // The tile's output, plane by plane: slot s, tile pixel (tx, ty) at
    // tile[s * kTileArea + ty * kTileWidth + tx]. Every slot of every pixel is written.
    std::vector<float> tile_buffer(size_t(n_slots) * kTileArea);
    float* const tile = tile_buffer.data();
    for (int by = by0; by < by1; ++by) {
      const int ty0 = by * kBlock, tile_h = std::min(kBlock, height - ty0);
      for (int tx0 = 0; tx0 < width; tx0 += kTileWidth) {
        const int tile_w = std::min(kTileWidth, width - tx0);
        for (int bx0 = tx0; bx0 < tx0 + tile_w; bx0 += kBlock) {
          // Pixels of this block, their generators and their accumulators.
          int px[16], py[16], count = 0;
          for (int j = 0; j < kBlock; ++j)
            for (int i = 0; i < kBlock; ++i) {
              const int x = bx0 + i, y = ty0 + j;
              if (x < width && y < height) {
                px[count] = x;
                py[count] = y;
                ++count;
              }
            }
          std::array<Pcg32, 16> rng;
          if (spp > 1)  // one sample per pixel is the pixel centre: no random numbers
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
              float side = 1;                        // -1: the vertex normals' back side
              if (dot(ng, dir) > 0) {                // seen from behind: shade the back side
                ng = -ng;
                in.normal = -in.normal;
                side = -1;
              }
              in.facing_normal = ng;
              in.shadow_origin =
                  L.terminator_offset
                      ? lifted_to_vertex_tangent_planes(mesh, tri, {b0, b1, b2}, in.position, side)
                      : in.position;
              in.has_uv = !mesh.uvs.empty();
              if (in.has_uv) in.uv = lerp_uv(mesh, tri, b0, b1, b2);

              Shaded& out = sh[k];
              out.position = in.position;
              if (mesh.rest_positions.size() == mesh.positions.size())
                out.rest_position = mesh.rest_positions[tri[0]] * b0 +
                                    mesh.rest_positions[tri[1]] * b1 +
                                    mesh.rest_positions[tri[2]] * b2;
              else
                out.rest_position = in.position;
              out.normal = in.normal;
              out.uv = in.uv;
              out.depth = dot(in.position - frame.origin, frame.forward);
              const Material& mat = scene.materials[size_t(mesh.material)];
              out.albedo = mat.base_color;
              if (mat.base_color_texture >= 0 && in.has_uv)
                out.albedo = out.albedo *
                             (*scene.textures)[size_t(mat.base_color_texture)].sample_rgb(in.uv);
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
                const Vec3 origin = it[k].shadow_origin + it[k].facing_normal * ray_epsilon;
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
              if (want_hull &&
                  hull_t[k] < (hit ? hits[k].t : std::numeric_limits<float>::infinity()))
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

          // Into the tile buffer: every slot, rendered or not (L1 stores; the flush below
          // copies only the planes that exist).
          const float inv = 1.0f / float(spp);
          for (int k = 0; k < count; ++k) {
            const Accum& a = acc[size_t(k)];
            float* const t = tile + (py[k] - ty0) * kTileWidth + (px[k] - tx0);
            auto put = [&](int slot, float v) { t[slot * kTileArea] = v; };
            auto put3 = [&](int slot, Vec3 v) {
              put(slot, v.x);
              put(slot + 1, v.y);
              put(slot + 2, v.z);
            };
            put3(kBeauty, a.beauty * inv);
            put(kBeauty + 3, a.coverage * inv);
            put3(kAlbedo, a.albedo * inv);
            put3(kLight, a.light * inv);
            put3(kDiffuse, a.diffuse * inv);
            put3(kSpecular, a.specular * inv);
            put3(kAmbient, L.ambient * a.coverage * inv);
            put(kHull, a.hull * inv);
            const Shaded& n = a.nearest;  // no hit: the no-hit values (Shaded's defaults)
            put(kDepth, n.depth);
            put3(kNormal, n.normal);
            put3(kPosition, n.position);
            put3(kRestPosition, n.rest_position);
            put(kUv, n.uv.x);
            put(kUv + 1, n.uv.y);
            put(kUv + 2, a.coverage * inv);  // UV.A, as Cycles writes its UV pass
            for (int d = 0; d < 4; ++d) put(kUvd + d, n.uvd[size_t(d)]);
            if (want_id)
              write_cryptomatte_ranks(ids[size_t(k)], crypto_layers.levels, t + kCrypto * kTileArea,
                                      kTileArea);
          }
        }
        flush_tile(slot_planes, tile, tx0, ty0, tile_w, tile_h);
      }
    }
    finish_streaming_stores();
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
