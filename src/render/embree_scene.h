#pragma once
// The one wrapper around Embree 3 (RAII for device and scenes, an error callback that turns
// Embree errors into Failures). Two BVHs per frame: the surfaces, and the inverted-hull
// shells (method.md §4) that the hull.A outline mask is traced against.

#include <memory>
#include <string>
#include <vector>

#include "render/scene.h"

namespace inkpass::render {

// The ISAs Embree 3 can be fixed to (its "isa=" device setting); anything else is refused.
inline const std::vector<std::string> kEmbreeIsas = {"sse2", "sse4.2", "avx", "avx2", "avx512"};

struct DeviceOptions {
  // Embree's ISA: empty for the best the CPU has; "sse4.2" makes goldens hold on any x86-64.
  // INKPASS_EMBREE_ISA in the environment overrides an empty value.
  std::string isa;
};

struct SurfaceHit {
  bool hit = false;
  float t = 0;
  unsigned mesh = 0;  // index into Scene::meshes
  unsigned triangle = 0;
  float u = 0, v = 0;     // Embree barycentrics: p = (1-u-v) v0 + u v1 + v v2
  Vec3 geometric_normal;  // unnormalised, Embree's winding
};

struct Ray {
  Vec3 origin;
  Vec3 direction;  // need not be unit
  float t_near = 0;
  float t_far = 1e30f;
};

class RayScene {
 public:
  // Builds both BVHs; each mesh's hull shell is offset by its hull_width (none if <= 0).
  // The scene must outlive the RayScene (hits index into it; the hull filter reads it).
  RayScene(const Scene& scene, const DeviceOptions& device);
  ~RayScene();
  RayScene(const RayScene&) = delete;
  RayScene& operator=(const RayScene&) = delete;

  // Largest ray packet: primary rays of a 4x4 pixel block (rtcIntersect16).
  static constexpr int kPacket = 16;

  // Closest hits against the surfaces of up to kPacket rays (coherent: one packet call).
  void intersect(const Ray* rays, int count, SurfaceHit* hits) const;
  // For each ray: is anything in the way within [t_near, t_far]? (shadow rays)
  void occluded(const Ray* rays, int count, bool* blocked) const;
  // For each ray: distance to the nearest back face of an inverted-hull shell, or +inf.
  void hull_back_faces(const Ray* rays, int count, float* t) const;

  const Scene& scene() const { return scene_; }

  struct Impl;

 private:
  const Scene& scene_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace inkpass::render
