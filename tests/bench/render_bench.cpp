// Renderer throughput at 1920x1080, 1 spp, on a scene of more than a million triangles
// (a 12x12 field of finely tessellated spheres on a ground plane). In one run:
//   BM_BareTraversal: the same primary, shadow and hull rays the render shoots, traced
//     through Embree with no shading (hit points and light directions precomputed);
//   BM_FullAovRender: render_frame with every default AOV.
// Both report rays per second (items/s). Run: build/release/tests/bench/inkpass_render_bench

#include <benchmark/benchmark.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <memory>
#include <vector>

#include "core/parallel.h"
#include "render/camera.h"
#include "render/embree_scene.h"
#include "render/renderer.h"
#include "support/meshes.h"

namespace {
using namespace inkpass;
using namespace inkpass::render;

constexpr int kWidth = 1920, kHeight = 1080;

struct Fixture {
  Scene scene;
  std::unique_ptr<RayScene> rays;
  Camera camera;
  size_t triangles = 0;

  Fixture() {
    for (int i = 0; i < 12; ++i)
      for (int j = 0; j < 12; ++j)  // 12*12 spheres x 7200 triangles = 1.04M
        scene.meshes.push_back(inkpass::test::uv_sphere("s" + std::to_string(i * 12 + j),
                                                        {float(i) - 5.5f, 0.45f, float(j) - 5.5f},
                                                        0.42f, 80, 45));
    for (auto& m : scene.meshes) m.hull_width = 0.01f;
    Mesh ground;
    ground.name = "ground";
    ground.positions = {{-8, 0, -8}, {8, 0, -8}, {-8, 0, 8}, {8, 0, 8}};
    ground.normals = {{0, 1, 0}, {0, 1, 0}, {0, 1, 0}, {0, 1, 0}};
    ground.uvs = {{0, 0}, {1, 0}, {0, 1}, {1, 1}};
    ground.indices = {0, 2, 1, 1, 2, 3};
    ground.in_hull = false;
    scene.meshes.push_back(ground);
    scene.materials.push_back({});
    scene.bounds_min = {-8, 0, -8};
    scene.bounds_max = {8, 1, 8};
    for (const auto& m : scene.meshes) triangles += m.indices.size() / 3;
    Light key;
    key.type = Light::Type::directional;
    key.direction = normalize(Vec3{0.4f, -1, -0.3f});
    scene.lights = {key};
    rays = std::make_unique<RayScene>(scene, DeviceOptions{});
    camera = look_at_camera({0, 7, 11}, {0, 0, 0}, {0, 1, 0}, 0.7f);
  }
};

Fixture& fixture() {
  static Fixture f;
  return f;
}

void BM_BareTraversal(benchmark::State& state) {
  inkpass::set_thread_count(int(state.range(0)));
  Fixture& f = fixture();
  // The render's own primary rays: pixel centres through the same camera frame.
  const CameraFrame view = camera_frame(f.camera, kWidth, kHeight);
  const Vec3 origin = view.origin;
  auto primary_direction = [&](int x, int y) {
    return view.direction(float(x) + 0.5f, float(y) + 0.5f);
  };
  const Vec3 to_light = -f.scene.lights[0].direction;
  const int blocks_x = kWidth / 4, blocks_y = kHeight / 4;
  // Precompute the shadow rays from the primary hits exactly as the integrator shoots them:
  // from the hit point, pushed off along the geometric normal turned towards the viewer.
  const float ray_epsilon =
      1e-4f * std::max(length(f.scene.bounds_max - f.scene.bounds_min), 1e-3f);
  std::vector<Ray> shadow(size_t(kWidth) * kHeight);
  std::vector<char> has_shadow(shadow.size(), 0);
  inkpass::parallel_rows(0, blocks_y, 4, [&](int b0, int b1) {
    for (int by = b0; by < b1; ++by)
      for (int bx = 0; bx < blocks_x; ++bx) {
        Ray r[16];
        SurfaceHit h[16];
        for (int k = 0; k < 16; ++k)
          r[k] = {origin, primary_direction(bx * 4 + k % 4, by * 4 + k / 4), 0,
                  std::numeric_limits<float>::infinity()};
        f.rays->intersect(r, 16, h);
        for (int k = 0; k < 16; ++k) {
          const size_t i = size_t(by * 4 + k / 4) * kWidth + size_t(bx * 4 + k % 4);
          if (!h[k].hit) continue;
          const Mesh& mesh = f.scene.meshes[h[k].mesh];
          const uint32_t* tri = &mesh.indices[size_t(h[k].triangle) * 3];
          const float w1 = h[k].u, w2 = h[k].v, w0 = 1 - w1 - w2;
          const Vec3 n = normalize(mesh.normals[tri[0]] * w0 + mesh.normals[tri[1]] * w1 +
                                   mesh.normals[tri[2]] * w2);
          Vec3 ng = normalize(h[k].geometric_normal);
          if (dot(ng, n) < 0) ng = -ng;
          if (dot(ng, r[k].direction) > 0) ng = -ng;
          has_shadow[i] = 1;
          shadow[i] = {origin + r[k].direction * h[k].t + ng * ray_epsilon, to_light, 0,
                       std::numeric_limits<float>::infinity()};
        }
      }
  });
  std::atomic<uint64_t> total{0};
  for (auto _ : state) {
    inkpass::parallel_rows(0, blocks_y, 4, [&](int b0, int b1) {
      uint64_t n = 0;
      for (int by = b0; by < b1; ++by)
        for (int bx = 0; bx < blocks_x; ++bx) {
          Ray r[16], s[16];
          SurfaceHit h[16];
          float hull[16];
          bool blocked[16];
          int ns = 0;
          for (int k = 0; k < 16; ++k) {
            r[k] = {origin, primary_direction(bx * 4 + k % 4, by * 4 + k / 4), 0,
                    std::numeric_limits<float>::infinity()};
            const size_t i = size_t(by * 4 + k / 4) * kWidth + size_t(bx * 4 + k % 4);
            if (has_shadow[i]) s[ns++] = shadow[i];
          }
          f.rays->intersect(r, 16, h);
          f.rays->hull_back_faces(r, 16, hull);
          if (ns) f.rays->occluded(s, ns, blocked);
          n += 32 + uint64_t(ns);
          benchmark::DoNotOptimize(h);
          benchmark::DoNotOptimize(hull);
          benchmark::DoNotOptimize(blocked);
        }
      total += n;
    });
  }
  state.SetItemsProcessed(int64_t(total.load()));
  state.counters["triangles"] = double(f.triangles);
}

void BM_FullAovRender(benchmark::State& state) {
  inkpass::set_thread_count(int(state.range(0)));
  Fixture& f = fixture();
  RenderSettings settings;
  settings.width = kWidth;
  settings.height = kHeight;
  uint64_t rays = 0;
  Image image;
  render_frame(*f.rays, f.camera, settings, image);  // allocate (and fault in) the planes once
  for (auto _ : state) {
    RenderStats stats;
    render_frame(*f.rays, f.camera, settings, image, &stats);
    benchmark::DoNotOptimize(image.channels().front().plane.data());
    rays += stats.primary_rays + stats.shadow_rays + stats.hull_rays;
  }
  state.SetItemsProcessed(int64_t(rays));
  state.counters["triangles"] = double(f.triangles);
}

BENCHMARK(BM_BareTraversal)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MeasureProcessCPUTime()
    ->MinTime(3);
BENCHMARK(BM_FullAovRender)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MeasureProcessCPUTime()
    ->MinTime(5);

}  // namespace

BENCHMARK_MAIN();
