// Embree 3.13 (embree3/rtcore.h, RTCIntersectContext): device, surface BVH, hull BVH.
// Inverted hull in a ray tracer (method.md §4): each mesh is copied with its vertices moved
// out along their normals; a ray that meets a BACK face of that shell (facing away from the
// ray, judged by its geometric normal turned to agree with the shell's vertex normals, so mesh
// winding does not matter) before it meets any surface is an outline pixel.

#include "render/embree_scene.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <limits>
#include <unordered_map>
#include <vector>

#include "core/diagnostics.h"

namespace inkpass::render {
namespace {

// Embree reports problems here as they happen; callers also check rtcGetDeviceError after
// each step that can fail and turn it into a Failure.
void embree_error(void*, RTCError code, const char* message) {
  if (code == RTC_ERROR_NONE) return;
  std::fprintf(stderr, "inkpass: warning[embree]: %s\n", message ? message : "unknown error");
}

[[noreturn]] void fail_embree(RTCDevice device, const std::string& what) {
  const RTCError e = device ? rtcGetDeviceError(device) : RTC_ERROR_UNKNOWN;
  throw Failure({Severity::error,
                 "embree",
                 what + " (Embree error " + std::to_string(int(e)) + ")",
                 {},
                 e == RTC_ERROR_OUT_OF_MEMORY ? "the scene is too large for memory" : ""},
                ExitCode::frame_failed);
}

// What the back-face test needs of a shell: its welded normals and its mesh's triangles.
struct ShellData {
  const std::vector<uint32_t>* indices = nullptr;
  std::vector<Vec3> normals;
};

// Accepts only hits on faces that look away from the ray (the inside of the shell). The
// face's true orientation is its geometric normal, turned to agree with the shell's vertex
// normals: that ignores the mesh's winding, and unlike the interpolated normal it does not
// tilt near corners (which would let front faces of a cube's shell through).
void keep_back_faces(const RTCFilterFunctionNArguments* args) {
  const auto* shell = static_cast<const ShellData*>(args->geometryUserPtr);
  for (unsigned i = 0; i < args->N; ++i) {
    if (args->valid[i] != -1) continue;
    const unsigned prim = RTCHitN_primID(args->hit, args->N, i);
    const uint32_t* tri = &(*shell->indices)[size_t(prim) * 3];
    const auto& n = shell->normals;
    const Vec3 outward = n[tri[0]] + n[tri[1]] + n[tri[2]];
    Vec3 ng{RTCHitN_Ng_x(args->hit, args->N, i), RTCHitN_Ng_y(args->hit, args->N, i),
            RTCHitN_Ng_z(args->hit, args->N, i)};
    if (dot(ng, outward) < 0) ng = -ng;
    const Vec3 dir{RTCRayN_dir_x(args->ray, args->N, i), RTCRayN_dir_y(args->ray, args->N, i),
                   RTCRayN_dir_z(args->ray, args->N, i)};
    if (dot(dir, ng) <= 0) args->valid[i] = 0;  // a front face: pass through it
  }
}

// Normals averaged over every vertex at the same position. A flat-shaded mesh has one
// vertex per face at each corner; offsetting those along their face normals would tear the
// shell open along every crease, and the outline with it.
std::vector<Vec3> welded_normals(const Mesh& mesh) {
  struct Key {
    uint32_t x, y, z;
    bool operator==(const Key&) const = default;
  };
  struct KeyHash {
    size_t operator()(const Key& k) const {
      return (size_t(k.x) * 73856093u) ^ (size_t(k.y) * 19349663u) ^ (size_t(k.z) * 83492791u);
    }
  };
  auto key_of = [](Vec3 p) {
    Key k;
    std::memcpy(&k.x, &p.x, 4);
    std::memcpy(&k.y, &p.y, 4);
    std::memcpy(&k.z, &p.z, 4);
    return k;
  };
  std::unordered_map<Key, Vec3, KeyHash> sums;
  sums.reserve(mesh.positions.size());
  for (size_t i = 0; i < mesh.positions.size(); ++i)
    sums[key_of(mesh.positions[i])] += mesh.normals[i];
  std::vector<Vec3> out(mesh.positions.size());
  for (size_t i = 0; i < mesh.positions.size(); ++i) {
    const Vec3 n = normalize(sums[key_of(mesh.positions[i])]);
    out[i] = length(n) > 0 ? n : mesh.normals[i];  // opposite normals cancel: keep the own
  }
  return out;
}

}  // namespace

struct RayScene::Impl {
  RTCDevice device = nullptr;
  RTCScene surfaces = nullptr;
  RTCScene hulls = nullptr;
  std::deque<ShellData> shells;  // a deque: the filter function holds their addresses

  ~Impl() {
    if (hulls) rtcReleaseScene(hulls);
    if (surfaces) rtcReleaseScene(surfaces);
    if (device) rtcReleaseDevice(device);
  }

  void add_mesh(RTCScene target, const std::string& name, const std::vector<Vec3>& positions,
                const std::vector<uint32_t>& triangles, unsigned id, ShellData* shell) {
    RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
    if (!geom) fail_embree(device, "cannot create a triangle geometry");
    auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(
        geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), positions.size()));
    auto* indices = static_cast<unsigned*>(
        rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                3 * sizeof(unsigned), triangles.size() / 3));
    if (!vertices || !indices) {
      rtcReleaseGeometry(geom);
      fail_embree(device, "cannot allocate geometry buffers for mesh '" + name + "'");
    }
    for (size_t i = 0; i < positions.size(); ++i) {
      vertices[3 * i + 0] = positions[i].x;
      vertices[3 * i + 1] = positions[i].y;
      vertices[3 * i + 2] = positions[i].z;
    }
    std::copy(triangles.begin(), triangles.end(), indices);
    if (shell) {
      rtcSetGeometryUserData(geom, shell);
      rtcSetGeometryIntersectFilterFunction(geom, keep_back_faces);
    }
    rtcCommitGeometry(geom);
    rtcAttachGeometryByID(target, geom, id);
    rtcReleaseGeometry(geom);
  }
};

RayScene::RayScene(const Scene& scene, const DeviceOptions& options)
    : scene_(scene), impl_(std::make_unique<Impl>()) {
  std::string isa = options.isa;
  if (isa.empty())
    if (const char* env = std::getenv("INKPASS_EMBREE_ISA")) isa = env;
  if (!isa.empty() && std::find(kEmbreeIsas.begin(), kEmbreeIsas.end(), isa) == kEmbreeIsas.end()) {
    // Embree ignores an ISA it does not know and picks its own: goldens would then differ.
    throw Failure({Severity::error,
                   "embree-isa",
                   "unknown Embree ISA '" + isa + "' (from --embree-isa or INKPASS_EMBREE_ISA)",
                   {},
                   "valid ISAs: sse2, sse4.2, avx, avx2, avx512"},
                  ExitCode::usage);
  }
  const std::string config = isa.empty() ? std::string() : "isa=" + isa;
  impl_->device = rtcNewDevice(config.empty() ? nullptr : config.c_str());
  if (!impl_->device) {
    throw Failure({Severity::error,
                   "embree",
                   "cannot create the Embree device ('" + config + "')",
                   {},
                   "valid ISAs: sse2, sse4.2, avx, avx2, avx512"},
                  ExitCode::usage);
  }
  rtcSetDeviceErrorFunction(impl_->device, embree_error, nullptr);

  impl_->surfaces = rtcNewScene(impl_->device);
  impl_->hulls = rtcNewScene(impl_->device);
  if (!impl_->surfaces || !impl_->hulls) fail_embree(impl_->device, "cannot create a scene");
  rtcSetSceneFlags(impl_->surfaces, RTC_SCENE_FLAG_ROBUST);
  rtcSetSceneFlags(impl_->hulls, RTC_SCENE_FLAG_ROBUST);

  for (unsigned id = 0; id < scene.meshes.size(); ++id) {
    const Mesh& mesh = scene.meshes[id];
    impl_->add_mesh(impl_->surfaces, mesh.name, mesh.positions, mesh.indices, id, nullptr);
    if (!mesh.in_hull || mesh.hull_width <= 0) continue;
    ShellData& shell = impl_->shells.emplace_back(ShellData{&mesh.indices, welded_normals(mesh)});
    std::vector<Vec3> offset(mesh.positions.size());
    for (size_t i = 0; i < offset.size(); ++i)
      offset[i] = mesh.positions[i] + shell.normals[i] * mesh.hull_width;
    impl_->add_mesh(impl_->hulls, mesh.name, offset, mesh.indices, id, &shell);
  }
  rtcCommitScene(impl_->surfaces);
  rtcCommitScene(impl_->hulls);
  if (rtcGetDeviceError(impl_->device) != RTC_ERROR_NONE)
    fail_embree(impl_->device, "cannot build the BVH");
}

RayScene::~RayScene() = default;

namespace {
// Packs up to 16 rays; lanes past `count` are masked off (valid = 0).
struct Packet16 {
  alignas(64) RTCRayHit16 rh;
  alignas(64) int valid[16];

  Packet16(const Ray* rays, int count) {
    for (int i = 0; i < 16; ++i) {
      const Ray& r = rays[i < count ? i : 0];
      valid[i] = i < count ? -1 : 0;
      rh.ray.org_x[i] = r.origin.x;
      rh.ray.org_y[i] = r.origin.y;
      rh.ray.org_z[i] = r.origin.z;
      rh.ray.dir_x[i] = r.direction.x;
      rh.ray.dir_y[i] = r.direction.y;
      rh.ray.dir_z[i] = r.direction.z;
      rh.ray.tnear[i] = r.t_near;
      rh.ray.tfar[i] = r.t_far;
      rh.ray.mask[i] = 0xffffffffu;
      rh.ray.time[i] = 0;
      rh.ray.flags[i] = 0;
      rh.ray.id[i] = unsigned(i);
      rh.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
      rh.hit.instID[0][i] = RTC_INVALID_GEOMETRY_ID;
    }
  }
};

RTCIntersectContext coherent_context() {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  return context;
}
}  // namespace

void RayScene::intersect(const Ray* rays, int count, SurfaceHit* hits) const {
  Packet16 p(rays, count);
  RTCIntersectContext context = coherent_context();
  rtcIntersect16(p.valid, impl_->surfaces, &context, &p.rh);
  for (int i = 0; i < count; ++i) {
    SurfaceHit& hit = hits[i];
    hit = {};
    if (p.rh.hit.geomID[i] == RTC_INVALID_GEOMETRY_ID) continue;
    hit.hit = true;
    hit.t = p.rh.ray.tfar[i];
    hit.mesh = p.rh.hit.geomID[i];
    hit.triangle = p.rh.hit.primID[i];
    hit.u = p.rh.hit.u[i];
    hit.v = p.rh.hit.v[i];
    hit.geometric_normal = {p.rh.hit.Ng_x[i], p.rh.hit.Ng_y[i], p.rh.hit.Ng_z[i]};
  }
}

void RayScene::occluded(const Ray* rays, int count, bool* blocked) const {
  Packet16 p(rays, count);
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);  // shadow rays are incoherent
  rtcOccluded16(p.valid, impl_->surfaces, &context, &p.rh.ray);
  for (int i = 0; i < count; ++i) blocked[i] = p.rh.ray.tfar[i] < 0;  // -inf on a hit
}

void RayScene::hull_back_faces(const Ray* rays, int count, float* t) const {
  Packet16 p(rays, count);
  RTCIntersectContext context = coherent_context();
  rtcIntersect16(p.valid, impl_->hulls, &context, &p.rh);
  for (int i = 0; i < count; ++i)
    t[i] = p.rh.hit.geomID[i] == RTC_INVALID_GEOMETRY_ID ? std::numeric_limits<float>::infinity()
                                                         : p.rh.ray.tfar[i];
}

}  // namespace inkpass::render
