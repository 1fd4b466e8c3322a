// The AOV integrator on analytic scenes built in the test: a sphere of known radius and
// distance, planes at known angles, checked against closed-form values.

#include "render/renderer.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/parallel.h"
#include "render/camera.h"
#include "render/cryptomatte.h"
#include "render/embree_scene.h"
#include "render/shading.h"
#include "support/meshes.h"

namespace inkpass::render {
namespace {

constexpr float kPi = 3.14159265358979f;

Mesh uv_sphere(const std::string& name, Vec3 centre, float radius) {
  return test::uv_sphere(name, centre, radius, 192, 96);
}

// A square of side `size` through `centre`, spanned by unit vectors e0, e1; UV = (s, t) * uv_scale.
Mesh quad(const std::string& name, Vec3 centre, Vec3 e0, Vec3 e1, float size, float uv_scale = 1) {
  Mesh m;
  m.name = name;
  const Vec3 n = normalize(cross(e0, e1));
  for (int j = 0; j < 2; ++j)
    for (int i = 0; i < 2; ++i) {
      m.positions.push_back(centre + e0 * (size * (float(i) - 0.5f)) +
                            e1 * (size * (float(j) - 0.5f)));
      m.normals.push_back(n);
      m.uvs.push_back({float(i) * uv_scale, float(j) * uv_scale});
    }
  m.indices = {0, 1, 2, 2, 1, 3};
  return m;
}

Scene scene_of(std::vector<Mesh> meshes) {
  Scene s;
  s.meshes = std::move(meshes);
  s.materials.push_back(Material{"grey", {0.5f, 0.5f, 0.5f}, -1});
  s.bounds_min = s.bounds_max = s.meshes.front().positions.front();
  for (const auto& m : s.meshes)
    for (const auto& p : m.positions) {
      s.bounds_min = min(s.bounds_min, p);
      s.bounds_max = max(s.bounds_max, p);
    }
  return s;
}

RenderSettings small(int w, int h) {
  RenderSettings s;
  s.width = w;
  s.height = h;
  return s;
}

const Camera kCamera = look_at_camera({0, 0, 0}, {0, 0, -1}, {0, 1, 0}, 40 * kPi / 180);

TEST(Renderer, SphereDepthNormalsAndBackground) {
  const float d = 5, r = 1;
  const Scene scene = scene_of({uv_sphere("ball", {0, 0, -d}, r)});
  const RayScene rays(scene, {});
  const Image img = render_frame(rays, kCamera, small(65, 65));
  // The centre pixel's ray is the view axis: Z = d - r (the tessellation's chord error is
  // below 1e-4 relative at 192x96 segments... at the pole it is exact).
  EXPECT_NEAR(img.plane("Z").at(32, 32), d - r, 1e-4f * (d - r));
  EXPECT_EQ(img.plane("A").at(0, 0), 0.0f);
  EXPECT_EQ(img.plane("Z").at(0, 0), 1e10f);
  EXPECT_EQ(img.plane("N.X").at(0, 0), 0.0f);
  int covered = 0;
  for (int y = 0; y < 65; ++y)
    for (int x = 0; x < 65; ++x) {
      if (img.plane("A").at(x, y) != 1.0f) continue;
      ++covered;
      const Vec3 n{img.plane("N.X").at(x, y), img.plane("N.Y").at(x, y), img.plane("N.Z").at(x, y)};
      EXPECT_NEAR(length(n), 1.0f, 2e-3f) << x << "," << y;  // half-float channel
      const Vec3 p{img.plane("P.X").at(x, y), img.plane("P.Y").at(x, y), img.plane("P.Z").at(x, y)};
      EXPECT_GT(dot(n, normalize(-p)), 0.0f) << "normal faces the camera at " << x << "," << y;
      // P agrees with Z (planar depth along -Z) and lies on the sphere.
      EXPECT_NEAR(-p.z, img.plane("Z").at(x, y), 1e-4f);
      EXPECT_NEAR(length(p - Vec3{0, 0, -d}), r, 2e-3f);
    }
  // Projected disc: radius atan(r / sqrt(d^2 - r^2)) of a 20 degree half-field.
  const float half = std::tan(20 * kPi / 180), proj = (r / std::sqrt(d * d - r * r)) / half * 32.5f;
  EXPECT_NEAR(float(covered), kPi * proj * proj, 0.03f * kPi * proj * proj);
}

TEST(Renderer, WorldToNdcMatchesThePixels) {
  const Scene scene = scene_of({uv_sphere("ball", {0.7f, -0.4f, -5}, 0.3f)});
  const RayScene rays(scene, {});
  const Image img = render_frame(rays, kCamera, small(80, 60));
  const Mat4 ndc = world_to_ndc(kCamera, 80.0f / 60.0f);
  for (int y = 0; y < 60; y += 3)
    for (int x = 0; x < 80; x += 3) {
      if (img.plane("A").at(x, y) != 1.0f) continue;
      const Vec3 p{img.plane("P.X").at(x, y), img.plane("P.Y").at(x, y), img.plane("P.Z").at(x, y)};
      const Vec3 q = ndc.transform_point(p);
      EXPECT_NEAR((q.x + 1) * 0.5f * 80, float(x) + 0.5f, 1e-2f);
      EXPECT_NEAR((1 - q.y) * 0.5f * 60, float(y) + 0.5f, 1e-2f);
    }
}

TEST(Renderer, UvDerivativesMatchFiniteDifferences) {
  // A plane tilted 50 degrees, UVs repeating 3 times: derivatives vary across the image.
  const Vec3 e1 = normalize(Vec3{0, std::cos(0.87f), -std::sin(0.87f)});
  const Scene scene = scene_of({quad("floor", {0, 0, -6}, {1, 0, 0}, e1, 8, 3)});
  const RayScene rays(scene, {});
  const Image img = render_frame(rays, kCamera, small(48, 48));
  int checked = 0;
  for (int y = 4; y < 44; ++y)
    for (int x = 4; x < 44; ++x) {
      const auto& U = img.plane("UV.U");
      const auto& V = img.plane("UV.V");
      if (img.plane("A").at(x + 1, y + 1) != 1 || img.plane("A").at(x, y) != 1) continue;
      EXPECT_NEAR(img.plane("UVd.X").at(x, y), U.at(x + 1, y) - U.at(x, y), 1e-4f);
      EXPECT_NEAR(img.plane("UVd.W").at(x, y), V.at(x, y + 1) - V.at(x, y), 2e-3f);
      EXPECT_NEAR(img.plane("UVd.Y").at(x, y), U.at(x, y + 1) - U.at(x, y), 1e-4f);
      ++checked;
    }
  EXPECT_GT(checked, 1000);
}

TEST(Renderer, LightOfATiltedPlaneFollowsMethodSection1) {
  // Plane facing +Z rotated 30 degrees about Y; one point light on the view axis.
  const float angle = 30 * kPi / 180;
  const Vec3 e0{std::cos(angle), 0, -std::sin(angle)}, e1{0, 1, 0};
  Scene scene = scene_of({quad("wall", {0, 0, -4}, e0, e1, 6)});
  Light light;
  light.type = Light::Type::point;
  light.position = {0, 0, 0};
  light.color = {1, 0.5f, 0.25f};
  light.intensity = 4;  // k: DFO = min(4 / 16, 1) = 0.25 at the centre pixel
  scene.lights = {light};
  RenderSettings settings = small(33, 33);
  settings.lighting.ambient = {0.05f, 0.05f, 0.05f};
  settings.lighting.shininess = 20;
  settings.lighting.diffuse = 1;
  settings.lighting.specular = 0.5f;
  const RayScene rays(scene, {});
  const Image img = render_frame(rays, kCamera, settings);
  // At the centre pixel: l = v = +Z in world, n = plane normal: n.l = cos 30, n.h = cos 30.
  const float nl = std::cos(angle), dfo = 4.0f / 16.0f;
  const float expected_r = dfo * (1.0f * nl + 0.5f * std::pow(nl, 20.0f)) + 0.05f;
  EXPECT_NEAR(img.plane("light.R").at(16, 16), expected_r, 2e-3f);
  EXPECT_NEAR(img.plane("light.G").at(16, 16),
              dfo * 0.5f * (nl + 0.5f * std::pow(nl, 20.0f)) + 0.05f, 2e-3f);
  // Beauty = albedo * light, and the components add up to light.
  RenderSettings parts = settings;
  parts.aovs = {Aov::light, Aov::light_components};
  const Image split = render_frame(rays, kCamera, parts);
  EXPECT_NEAR(split.plane("light_diffuse.R").at(16, 16) +
                  split.plane("light_specular.R").at(16, 16) +
                  split.plane("light_ambient.R").at(16, 16),
              split.plane("light.R").at(16, 16), 1e-6f);
  EXPECT_NEAR(split.plane("light_diffuse.R").at(16, 16), dfo * nl, 2e-3f);
  EXPECT_NEAR(img.plane("R").at(16, 16), 0.5f * img.plane("light.R").at(16, 16), 2e-3f);
}

TEST(Renderer, ShadowsDarkenWhatIsBehindAnOccluder) {
  Scene scene = scene_of({quad("wall", {0, 0, -6}, {1, 0, 0}, {0, 1, 0}, 10),
                          quad("blocker", {0, 0, -3}, {1, 0, 0}, {0, 1, 0}, 0.5f)});
  Light light;
  light.type = Light::Type::directional;
  light.direction = normalize(Vec3{0.5f, 0, -1});
  scene.lights = {light};
  const RayScene rays(scene, {});
  RenderSettings settings = small(64, 64);
  settings.lighting.ambient = {0, 0, 0};
  settings.aovs = {Aov::light};
  const Image lit = render_frame(rays, kCamera, settings);
  settings.lighting.shadows = false;
  const Image unshadowed = render_frame(rays, kCamera, settings);
  double with = 0, without = 0;
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) {
      with += lit.plane("light.R").at(x, y);
      without += unshadowed.plane("light.R").at(x, y);
    }
  EXPECT_LT(with, without * 0.99);
}

// A smooth-shaded low-poly sphere lit from the side: its flat facets shadow points that the
// smooth normals call lit (stair steps along the terminator) unless shadow rays start from
// the vertices' tangent planes (Hanika 2021). Counted: pixels lit without shadows (n.l of
// the shading normal over 0.05) that the sphere's own facets put in shadow.
TEST(Renderer, TerminatorOffsetRemovesTheFacetsSelfShadowing) {
  Scene scene = scene_of({test::uv_sphere("ball", {0, 0, -5}, 1, 8, 5)});
  Light light;
  light.type = Light::Type::directional;
  light.direction = normalize(Vec3{-1, 0.3f, -0.4f});
  scene.lights = {light};
  const RayScene rays(scene, {});
  RenderSettings settings = small(160, 160);
  settings.lighting.ambient = {0, 0, 0};
  settings.lighting.specular = 0;
  settings.aovs = {Aov::light};
  auto self_shadowed = [&](bool offset) {
    settings.lighting.terminator_offset = offset;
    settings.lighting.shadows = false;
    const Image unshadowed = render_frame(rays, kCamera, settings);
    settings.lighting.shadows = true;
    const Image lit = render_frame(rays, kCamera, settings);
    int count = 0, lit_pixels = 0;
    for (int y = 0; y < 160; ++y)
      for (int x = 0; x < 160; ++x) {
        if (unshadowed.plane("light.R").at(x, y) <= 0.05f) continue;
        ++lit_pixels;
        count += lit.plane("light.R").at(x, y) == 0.0f ? 1 : 0;
      }
    EXPECT_GT(lit_pixels, 2000);
    return count;
  };
  const int before = self_shadowed(false), after = self_shadowed(true);
  EXPECT_GT(before, 200) << "the scene no longer shows the terminator problem";
  EXPECT_EQ(after, 0) << before << " before";
}

// Pref is the rest position interpolated over the hit triangle: a sphere moved 0.5 along x
// from its rest pose has Pref = P - (0.5, 0, 0) wherever it is hit, and 0 elsewhere.
TEST(Renderer, PrefIsTheRestPositionOfTheHitPoint) {
  render::Mesh moved = test::uv_sphere("ball", {0.5f, 0, -5}, 1, 24, 12);
  moved.rest_positions = test::uv_sphere("ball", {0, 0, -5}, 1, 24, 12).positions;
  const Scene scene = scene_of({moved});
  const RayScene rays(scene, {});
  RenderSettings settings = small(64, 48);
  settings.aovs = {Aov::position, Aov::rest_position};
  const Image image = render_frame(rays, kCamera, settings);
  int hit = 0;
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 64; ++x) {
      const float px = image.plane("P.X").at(x, y), prefx = image.plane("Pref.X").at(x, y);
      if (image.plane("P.Z").at(x, y) == 0) {
        EXPECT_EQ(prefx, 0.0f);
        continue;
      }
      ++hit;
      EXPECT_NEAR(prefx, px - 0.5f, 1e-4f) << x << "," << y;
      EXPECT_NEAR(image.plane("Pref.Y").at(x, y), image.plane("P.Y").at(x, y), 1e-4f);
      EXPECT_NEAR(image.plane("Pref.Z").at(x, y), image.plane("P.Z").at(x, y), 1e-4f);
    }
  EXPECT_GT(hit, 200);
}

TEST(Renderer, IdenticalForAnyThreadCountAndAcrossRuns) {
  const Scene scene =
      scene_of({uv_sphere("a", {-0.6f, 0, -5}, 0.8f), uv_sphere("b", {0.7f, 0.2f, -6}, 1)});
  const RayScene rays(scene, {});
  RenderSettings settings = small(70, 50);
  settings.samples_per_pixel = 4;
  set_thread_count(1);
  const Image one = render_frame(rays, kCamera, settings);
  set_thread_count(2);
  const Image two = render_frame(rays, kCamera, settings);
  set_thread_count(0);
  const Image again = render_frame(rays, kCamera, settings);
  for (const auto& c : one.channels())
    for (int y = 0; y < 50; ++y)
      for (int x = 0; x < 70; ++x) {
        ASSERT_EQ(c.plane.at(x, y), two.plane(c.name).at(x, y)) << c.name << " " << x << "," << y;
        ASSERT_EQ(c.plane.at(x, y), again.plane(c.name).at(x, y)) << c.name;
      }
}

TEST(Renderer, CryptomatteRanksNameTheObjects) {
  const Scene scene =
      scene_of({uv_sphere("left", {-0.6f, 0, -5}, 0.8f), uv_sphere("right", {0.9f, 0, -5}, 0.8f)});
  const RayScene rays(scene, {});
  RenderSettings settings = small(64, 32);
  settings.samples_per_pixel = 9;
  const Image img = render_frame(rays, kCamera, settings);
  const auto& id0 = img.plane("CryptoObject00.R");
  const auto& cov0 = img.plane("CryptoObject00.G");
  EXPECT_EQ(id0.at(32 - 8, 16), cryptomatte_id("left"));
  EXPECT_EQ(cov0.at(32 - 8, 16), 1.0f);
  EXPECT_EQ(id0.at(32 + 12, 16), cryptomatte_id("right"));
  EXPECT_EQ(id0.at(0, 0), 0.0f);  // background: no object
  // Edge pixels split their coverage; rank 0 + rank 1 = alpha.
  for (int x = 0; x < 64; ++x) {
    const float a = img.plane("A").at(x, 16);
    const float sum = cov0.at(x, 16) + img.plane("CryptoObject00.A").at(x, 16);
    EXPECT_NEAR(sum, a, 1e-6f) << x;
  }
  const auto manifest = std::get<std::string>(img.metadata().at("cryptomatte/3ae39a5/manifest"));
  EXPECT_NE(manifest.find("\"left\""), std::string::npos) << manifest;
}

TEST(Renderer, DataAovsComeFromTheClosestSampleNotAnAverage) {
  const Scene scene = scene_of({quad("near", {-0.5f, 0, -3}, {1, 0, 0}, {0, 1, 0}, 1),
                                quad("far", {0, 0, -8}, {1, 0, 0}, {0, 1, 0}, 20)});
  const RayScene rays(scene, {});
  RenderSettings settings = small(64, 64);
  settings.samples_per_pixel = 16;
  const Image img = render_frame(rays, kCamera, settings);
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) {
      const float z = img.plane("Z").at(x, y);
      EXPECT_TRUE(std::abs(z - 3) < 1e-3f || std::abs(z - 8) < 1e-3f) << "averaged depth " << z;
    }
}

TEST(Renderer, InvertedHullOutlinesTheSilhouetteOnly) {
  const float d = 5, r = 1;
  Scene scene = scene_of({uv_sphere("ball", {0, 0, -d}, r)});
  scene.meshes[0].hull_width = 0.05f;
  const RayScene rays(scene, {});
  RenderSettings settings = small(129, 129);
  const Image img = render_frame(rays, kCamera, settings);
  const float half = std::tan(20 * kPi / 180);
  const float inner = (r / std::sqrt(d * d - r * r)) / half * 64.5f;
  const float outer = ((r + 0.05f) / std::sqrt(d * d - (r + 0.05f) * (r + 0.05f))) / half * 64.5f;
  for (int y = 0; y < 129; ++y)
    for (int x = 0; x < 129; ++x) {
      const float dist = std::hypot(float(x) + 0.5f - 64.5f, float(y) + 0.5f - 64.5f);
      const float h = img.plane("hull.A").at(x, y);
      if (dist < inner - 1 || dist > outer + 1) {
        EXPECT_EQ(h, 0.0f) << x << "," << y;
      }
      if (dist > inner + 1 && dist < outer - 1) {
        EXPECT_EQ(h, 1.0f) << x << "," << y;
      }
    }
}

TEST(Shading, BlinnPhongAndFalloff) {
  EXPECT_FLOAT_EQ(distance_falloff(10000, 100 * 100), 1.0f);
  EXPECT_FLOAT_EQ(distance_falloff(10000, 200 * 200), 0.25f);
  const Lit l = blinn_phong({0, 0, 1}, {0, 0, 1}, {0, 0, 1}, 8);
  EXPECT_FLOAT_EQ(l.diffuse, 1);
  EXPECT_FLOAT_EQ(l.specular, 1);
  const Lit behind = blinn_phong({0, 0, 1}, {0, 0, -1}, {0, 0, 1}, 8);
  EXPECT_EQ(behind.diffuse, 0);
  EXPECT_EQ(behind.specular, 0);  // lit.z is 0 when n.l <= 0
}

}  // namespace
}  // namespace inkpass::render
