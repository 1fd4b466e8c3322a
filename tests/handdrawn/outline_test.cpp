// Outline (method.md §4): Sobel of a constant image is 0 everywhere, borders included; an
// analytic sphere's silhouette lies at its projected radius and is closed; a plane seen at
// 80 degrees from its normal has no depth edges with the planar normalisation (and has them
// with the plain Sobel); width_px gives lines that wide.

#include <gtest/gtest.h>
#include <hwy/targets.h>

#include <cmath>
#include <deque>

#include "graph/engine.h"
#include "graph/graph.h"
#include "io/image_io.h"
#include "nodes/all_nodes.h"
#include "nodes/node_test_support.h"
#include "nodes/outline_kernels.h"
#include "support/test_support.h"

namespace inkpass::nodes {
namespace {

constexpr float kNoHit = 1e10f;
constexpr int kSize = 96;
constexpr float kFocalPx = 100.0f;  // pinhole: pixel offset = focal * x / z

// Planar depth (camera z) of a sphere of radius r at distance d on the optical axis.
Plane sphere_depth(float r, float d) {
  Plane z(kSize, kSize);
  for (int y = 0; y < kSize; ++y)
    for (int x = 0; x < kSize; ++x) {
      // Ray through the pixel centre: direction (u, v, 1).
      float u = (x + 0.5f - kSize / 2.0f) / kFocalPx, v = (y + 0.5f - kSize / 2.0f) / kFocalPx;
      float a = u * u + v * v + 1, b = -2 * d, c = d * d - r * r;
      float disc = b * b - 4 * a * c;
      z.at(x, y) = disc < 0 ? kNoHit : (-b - std::sqrt(disc)) / (2 * a);  // t along (u,v,1) is z
    }
  return z;
}

// A plane through (0, 0, d) whose normal is `angle` from the view axis, tilted about x.
Plane tilted_plane_depth(float angle_deg, float d) {
  Plane z(kSize, kSize);
  float a = angle_deg * float(M_PI) / 180;
  float ny = std::sin(a), nz = -std::cos(a);  // normal facing the camera
  for (int y = 0; y < kSize; ++y)
    for (int x = 0; x < kSize; ++x) {
      float v = (y + 0.5f - kSize / 2.0f) / kFocalPx;
      // n . (t (u, v, 1) - (0, 0, d)) = 0
      float denominator = ny * v + nz;
      float t = nz * d / denominator;
      z.at(x, y) = denominator < 0 && t > 0 ? t : kNoHit;
    }
  return z;
}

// Runs an Outline over `aovs` (written as a float EXR) with `inputs` (JSON members linking
// its ports to the Read "r") and `params` (a JSON object), through the engine.
std::shared_ptr<const Image> run_outline(const Image& aovs, const std::string& inputs,
                                         const std::string& params) {
  test::ScratchDir dir;
  test::write_float_exr(aovs, dir.file("a.exr"));
  std::string text = R"({"format": "inkpass-graph", "version": 1, "nodes": {
    "r": {"type": "Read", "params": {"path": "a.exr"}},
    "ink": {"type": "Outline", "inputs": {)" +
                     inputs + R"(}, "params": )" + params + R"(},
    "out": {"type": "Write", "inputs": {"image": "ink"}, "params": {"path": "ink.exr", "type": "float"}}}})";
  graph::Cache cache;
  return test::run_graph(text, dir.file("g.jsonc"), "ink", cache);
}

// An Outline on a depth plane; returns the A (coverage) plane.
Plane outline_of(const Plane& depth, const std::string& params) {
  Image image(depth.width(), depth.height());
  image.add_channel("Z") = depth;
  return run_outline(image, R"("depth": "r.depth")", params)->plane("A");
}

TEST(Outline, SobelOfAConstantImageIsZeroEverywhere) {
  Plane constant(13, 7);
  constant.fill(0.37f);
  for (int y = 0; y < 7; ++y)
    for (int x = 0; x < 13; ++x)
      EXPECT_EQ(kernels::sobel_magnitude(constant, x, y), 0.0f) << x << "," << y;
}

TEST(Outline, SphereSilhouetteIsAtTheProjectedRadiusAndClosed) {
  const float r = 1.0f, d = 4.0f;
  Plane lines = outline_of(sphere_depth(r, d), R"({"width_px": 1, "crease_angle_deg": 0})");
  // Projected radius of a sphere's silhouette: focal * r / sqrt(d^2 - r^2).
  const float radius_px = kFocalPx * r / std::sqrt(d * d - r * r);
  int line_pixels = 0;
  for (int y = 0; y < kSize; ++y)
    for (int x = 0; x < kSize; ++x) {
      if (lines.at(x, y) < 0.5f) continue;
      ++line_pixels;
      float dist = std::hypot(x + 0.5f - kSize / 2.0f, y + 0.5f - kSize / 2.0f);
      EXPECT_NEAR(dist, radius_px, 1.0f) << x << "," << y;
    }
  // An 8-connected digital circle has about 4 sqrt(2) r pixels.
  EXPECT_GT(line_pixels, int(5 * radius_px));

  // Closed: a 4-connected flood fill from the centre through non-line pixels stays inside.
  std::vector<bool> seen(size_t(kSize * kSize), false);
  std::deque<std::pair<int, int>> queue{{kSize / 2, kSize / 2}};
  seen[size_t(kSize / 2 * kSize + kSize / 2)] = true;
  while (!queue.empty()) {
    auto [x, y] = queue.front();
    queue.pop_front();
    ASSERT_TRUE(x > 0 && y > 0 && x < kSize - 1 && y < kSize - 1)
        << "the silhouette leaks at " << x << "," << y;
    for (auto [dx, dy] : {std::pair{1, 0}, {-1, 0}, {0, 1}, {0, -1}}) {
      int nx = x + dx, ny = y + dy;
      if (seen[size_t(ny * kSize + nx)] || lines.at(nx, ny) >= 0.5f) continue;
      seen[size_t(ny * kSize + nx)] = true;
      queue.emplace_back(nx, ny);
    }
  }
}

TEST(Outline, PlaneAtEightyDegreesHasNoDepthEdgesWhenNormalised) {
  Plane plane = tilted_plane_depth(80.0f, 5.0f);
  ASSERT_LT(plane.at(kSize / 2, kSize / 2), kNoHit);
  auto count = [](const Plane& lines) {
    int n = 0;
    for (int y = 0; y < lines.height(); ++y)
      for (int x = 0; x < lines.width(); ++x) n += lines.at(x, y) > 0 ? 1 : 0;
    return n;
  };
  // The plane meets the background at the horizon, which is a real silhouette: count only
  // the rows well below it.
  auto below_horizon = [](Plane lines) {
    for (int y = 0; y < lines.height(); ++y)
      for (int x = 0; x < lines.width(); ++x)
        if (y < kSize / 2 + 10) lines.at(x, y) = 0;
    return lines;
  };
  EXPECT_EQ(count(below_horizon(outline_of(plane, R"({"width_px": 1})"))), 0);
  EXPECT_GT(count(below_horizon(outline_of(
                plane, R"({"width_px": 1, "depth_mode": "sobel", "depth_threshold": 0.2})"))),
            100);
}

TEST(Outline, WidthPxGivesLinesThatWide) {
  // A near plane on the left half, a far one on the right: one vertical silhouette.
  Plane step(64, 32);
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x < 64; ++x) step.at(x, y) = x < 32 ? 2.0f : 6.0f;
  for (float width : {1.0f, 2.0f, 3.0f, 5.0f}) {
    Plane lines = outline_of(step, R"({"width_px": )" + std::to_string(width) + "}");
    for (int y = 4; y < 28; ++y) {
      float across = 0;
      for (int x = 0; x < 64; ++x) across += lines.at(x, y);
      EXPECT_NEAR(across, width, 1e-3) << "width " << width << " row " << y;
    }
  }
}

// A bevelled edge: two faces meeting along a line at 20 degrees to the rows, the normal turning
// 90 degrees across a bevel `bevel_px` wide (a smoothstep, as a rounded edge's shading
// normals do). Where the turn between neighbours hovers at the crease angle, the per-pixel
// test flickers.
Image bevel_normals(float bevel_px) {
  constexpr int kW = 160, kH = 120;
  const float a = 20.0f * float(M_PI) / 180, px = -std::sin(a), py = std::cos(a);
  Image image(kW, kH);
  Plane& nx = image.add_channel("N.X");
  Plane& ny = image.add_channel("N.Y");
  Plane& nz = image.add_channel("N.Z");
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const float s = (float(x) - kW / 2.0f) * px + (float(y) - kH / 2.0f) * py;  // across
      const float t = std::clamp(s / bevel_px + 0.5f, 0.0f, 1.0f);
      const float turn = float(M_PI) / 2 * t * t * (3 - 2 * t);
      nx.at(x, y) = std::sin(turn) * px;
      ny.at(x, y) = std::sin(turn) * py;
      nz.at(x, y) = std::cos(turn);
    }
  return image;
}

// The share of line pixels (A > 0.5) in 8-connected runs of fewer than 5 pixels: dots.
double share_in_short_runs(const Plane& a) {
  const int w = a.width(), h = a.height();
  std::vector<int> seen(size_t(w) * size_t(h), 0);
  int line = 0, in_short = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      if (!(a.at(x, y) > 0.5f) || seen[size_t(y * w + x)]) continue;
      std::deque<std::pair<int, int>> todo{{x, y}};
      seen[size_t(y * w + x)] = 1;
      int size = 0;
      while (!todo.empty()) {
        auto [cx, cy] = todo.front();
        todo.pop_front();
        ++size;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const int qx = cx + dx, qy = cy + dy;
            if (qx < 0 || qy < 0 || qx >= w || qy >= h || seen[size_t(qy * w + qx)] ||
                !(a.at(qx, qy) > 0.5f))
              continue;
            seen[size_t(qy * w + qx)] = 1;
            todo.push_back({qx, qy});
          }
      }
      line += size;
      if (size < 5) in_short += size;
    }
  return line > 0 ? double(in_short) / line : 0.0;
}

Plane creases_of(const Image& normals, const std::string& params) {
  return run_outline(normals, R"("normal": "r.normal")", params)->plane("A");
}

// Continuous creases (issue 15): on a bevel whose turn between neighbours hovers at the crease
// angle, the per-pixel test alone breaks the crease into dots; hysteresis links them into one
// line, and adds no line where no edge is strong.
TEST(Outline, HysteresisMakesABevelOneLine) {
  auto line_pixels = [](const Plane& a) {
    int count = 0;
    for (int y = 0; y < a.height(); ++y)
      for (int x = 0; x < a.width(); ++x) count += a.at(x, y) > 0.5f ? 1 : 0;
    return count;
  };
  // Measured: bevels of 3.4 and 3.5 px give 116 and 58 line pixels, all in dots, without
  // hysteresis; 408 and 416 pixels, none in dots, with it (the line is about 170 px long).
  for (float bevel : {3.4f, 3.5f}) {
    SCOPED_TRACE(bevel);
    const Image normals = bevel_normals(bevel);
    const Plane before = creases_of(normals, R"({"width_px": 1, "hysteresis": 1})");
    const Plane after = creases_of(normals, R"({"width_px": 1})");
    EXPECT_GT(share_in_short_runs(before), 0.9);
    EXPECT_LT(line_pixels(before), 150);
    EXPECT_LT(share_in_short_runs(after), 0.02);
    EXPECT_GT(line_pixels(after), 300);
  }
  // A bevel whose turn stays under the angle everywhere has no strong pixel: no line at all.
  EXPECT_EQ(line_pixels(creases_of(bevel_normals(4.0f), R"({"width_px": 1})")), 0);
}

// Line styles per edge kind (issue 15): each kind's lines are as wide as its style asks,
// measured across a straight edge made by that kind alone, and drawn in its colour.
TEST(Outline, EachEdgeKindDrawsItsOwnWidthAndColour) {
  constexpr int kW = 64, kH = 32;
  const std::string styles = R"({"crease": {"width_px": 1.5, "color": [1, 0, 0]},
      "color": {"width_px": 3, "color": [0, 1, 0]}, "id": {"width_px": 2.5, "color": [0, 0, 1]},
      "silhouette": {"width_px": 4}})";
  struct Case {
    const char* kind;
    float width;
    std::array<float, 3> colour;
  };
  for (const Case& c : {Case{"silhouette", 4, {0, 0, 0}}, Case{"crease", 1.5f, {1, 0, 0}},
                        Case{"color", 3, {0, 1, 0}}, Case{"id", 2.5f, {0, 0, 1}}}) {
    SCOPED_TRACE(c.kind);
    const std::string kind = c.kind;
    Image aovs(kW, kH);
    Plane& z = aovs.add_channel("Z");
    Plane& nx = aovs.add_channel("N.X");
    aovs.add_channel("N.Y");
    Plane& nz = aovs.add_channel("N.Z");
    Plane& albedo = aovs.add_channel("albedo.R");
    aovs.add_channel("albedo.G");
    aovs.add_channel("albedo.B");
    Plane& id = aovs.add_channel("CryptoObject00.R");
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x) {
        const bool right = x >= kW / 2;
        z.at(x, y) = kind == "silhouette" && right ? 6.0f : 2.0f;
        const float turn = kind == "crease" && right ? 1.0f : 0.0f;  // 57 degrees
        nx.at(x, y) = std::sin(turn);
        nz.at(x, y) = std::cos(turn);
        albedo.at(x, y) = kind == "color" && right ? 0.9f : 0.1f;
        id.at(x, y) = kind == "id" && right ? 2.0f : 1.0f;
      }
    const auto ink = run_outline(
        aovs, R"("depth": "r.depth", "normal": "r.normal", "color": "r.albedo", "id": "r.id")",
        R"({"styles": )" + styles + "}");
    for (int y = 6; y < kH - 6; ++y) {
      float across = 0;
      for (int x = 0; x < kW; ++x) across += ink->plane("A").at(x, y);
      EXPECT_NEAR(across, c.width, 0.25) << "row " << y;
    }
    // The line's middle, in its colour (premultiplied by a coverage of 1 there).
    int x_mid = 0;
    for (int x = 0; x < kW; ++x)
      if (ink->plane("A").at(x, kH / 2) > ink->plane("A").at(x_mid, kH / 2)) x_mid = x;
    EXPECT_FLOAT_EQ(ink->plane("A").at(x_mid, kH / 2), 1.0f);
    EXPECT_FLOAT_EQ(ink->plane("R").at(x_mid, kH / 2), c.colour[0]);
    EXPECT_FLOAT_EQ(ink->plane("G").at(x_mid, kH / 2), c.colour[1]);
    EXPECT_FLOAT_EQ(ink->plane("B").at(x_mid, kH / 2), c.colour[2]);
  }
}

// Thin parts (issue 15): with 4 px lines and the default thin_parts 0.25, a 3 px bar in
// front of the background gets 1 px lines (the floor) and an 8 px bar 2 px ones, so their
// middles stay visible, while a 32 px block keeps its 4 px line; thin_parts 0 is the old
// width, which covers the whole 3 px bar.
TEST(Outline, LinesOnThinPartsAreNoWiderThanAFractionOfThePart) {
  constexpr int kW = 112, kH = 32, kBar = 56, kWideBar = 80;
  Plane z(kW, kH);
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const bool block = x >= 8 && x < 40, bar = x >= kBar && x < kBar + 3;
      const bool wide_bar = x >= kWideBar && x < kWideBar + 8;
      z.at(x, y) = block || bar || wide_bar ? 2.0f : kNoHit;
    }
  EXPECT_FLOAT_EQ(kernels::surface_thickness(z, kBar, kH / 2, 16, 0.1f), 3.0f);
  EXPECT_FLOAT_EQ(kernels::surface_thickness(z, kWideBar + 7, kH / 2, 16, 0.1f), 8.0f);
  EXPECT_FLOAT_EQ(kernels::surface_thickness(z, 8, kH / 2, 16, 0.1f), 17.0f);  // the limit
  EXPECT_EQ(kernels::surface_thickness(z, 45, kH / 2, 16, 0.1f), 0.0f);
  const auto across = [](const Plane& a, int y, int x0, int x1) {
    float sum = 0;
    for (int x = x0; x < x1; ++x) sum += a.at(x, y);
    return sum;
  };
  const Plane tapered = outline_of(z, R"({"width_px": 4})");
  const Plane old = outline_of(z, R"({"width_px": 4, "thin_parts": 0})");
  for (int y = 6; y < kH - 6; ++y) {
    SCOPED_TRACE("row " + std::to_string(y));
    EXPECT_NEAR(across(tapered, y, 0, 24), 4.0f, 0.25f);   // the block's left line
    EXPECT_NEAR(across(tapered, y, 48, 68), 2.0f, 0.25f);  // two 1 px lines
    EXPECT_EQ(tapered.at(kBar + 1, y), 0.0f);
    EXPECT_NEAR(across(tapered, y, 72, 96), 4.0f, 0.25f);  // two 2 px lines
    EXPECT_LT(tapered.at(kWideBar + 2, y), 0.5f);
    EXPECT_FLOAT_EQ(old.at(kBar + 1, y), 1.0f);
    EXPECT_NEAR(across(old, y, 0, 24), 4.0f, 0.25f);
  }
}

// A style for a kind that does not exist, or a bad field, is a validation error at styles.
TEST(Outline, BadStylesAreRefusedWithTheKindNamed) {
  Plane step(16, 8);
  step.fill(2.0f);
  for (const auto& [styles, expected] :
       {std::pair{R"({"creese": {"width_px": 1}})", "no edge kind 'creese'"},
        std::pair{R"({"crease": {"width_px": 100}})", "styles.crease.width_px must be"},
        std::pair{R"({"hull": {"width_px": 2}})", "styles.hull: no field 'width_px'"},
        std::pair{R"({"id": {"color": [1, "red", 0]}})", "styles.id.color must be"}}) {
    try {
      outline_of(step, std::string(R"({"styles": )") + styles + "}");
      ADD_FAILURE() << styles << " was accepted";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(expected), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("param-range"), std::string::npos) << e.what();
    }
  }
}

TEST(Outline, SimdRowKernelsEqualTheReferenceOnEveryTarget) {
  // Depth: a sphere and a tilted plane side by side with noise; normals: random unit vectors
  // in patches, with background holes. Widths around multiples of 16 (rows without padding).
  for (int width : {15, 16, 17, 64, 96}) {
    const int height = 24;
    Plane z(width, height), nx(width, height), ny(width, height), nz(width, height);
    unsigned seed = 7;
    auto random = [&] {
      seed = seed * 1664525u + 1013904223u;
      return float(seed >> 8) / float(1 << 24);
    };
    for (int y = 0; y < height; ++y)
      for (int x = 0; x < width; ++x) {
        z.at(x, y) = (x / 5 + y / 4) % 3 == 0 ? kNoHit : 2.0f + 0.05f * float(x) + 0.5f * random();
        float a = float((x / 4 + y / 3) % 5), b = random() * 0.2f;
        bool hole = (x * 7 + y * 3) % 11 == 0;
        nx.at(x, y) = hole ? 0 : std::cos(a) * std::cos(b);
        ny.at(x, y) = hole ? 0 : std::sin(a) * std::cos(b);
        nz.at(x, y) = hole ? 0 : std::sin(b);
      }
    int compared = 0;
    float edges[3] = {0, 0, 0};
    for (int64_t target : hwy::SupportedAndGeneratedTargets()) {
      hwy::SetSupportedTargetsForTest(target);
      for (int y = 0; y < height; ++y) {
        // Rows 3 and 4: hysteresis's weak edges, from the same pass as rows 0 and 1 (the
        // SIMD kernels, and the reference's two-threshold form in `both`), against the
        // reference with the weak threshold alone.
        Plane simd(width, 5), reference(width, 5), both(width, 5);
        kernels::depth_edges_row_simd(z, y, 0.1f, simd.row(0), 0.05f, simd.row(3));
        kernels::depth_edges_row_reference(z, y, 0.1f, reference.row(0));
        kernels::depth_edges_row_reference(z, y, 0.05f, reference.row(3));
        kernels::depth_edges_row_reference(z, y, 0.1f, both.row(0), 0.05f, both.row(3));
        kernels::normal_edges_row_simd(nx, ny, nz, y, 0.2f, simd.row(1), 0.1f, simd.row(4));
        kernels::normal_edges_row_reference(nx, ny, nz, y, 0.2f, reference.row(1));
        kernels::normal_edges_row_reference(nx, ny, nz, y, 0.1f, reference.row(4));
        kernels::normal_edges_row_reference(nx, ny, nz, y, 0.2f, both.row(1), 0.1f, both.row(4));
        kernels::sobel_edges_row_simd(nx, y, 0.5f, simd.row(2));
        kernels::sobel_edges_row_reference(nx, y, 0.5f, reference.row(2));
        kernels::sobel_edges_row_reference(nx, y, 0.5f, both.row(2));
        for (int r = 0; r < 5; ++r)
          for (int x = 0; x < width; ++x) {
            ASSERT_EQ(both.at(x, r), reference.at(x, r)) << "row " << r << " at " << x << "," << y;
            ASSERT_EQ(simd.at(x, r), reference.at(x, r))
                << (r % 3 == 0   ? "depth"
                    : r % 3 == 1 ? "normal"
                                 : "sobel")
                << " at " << x << "," << y << " width " << width << " on "
                << hwy::TargetName(target);
            ++compared;
            if (r < 3) edges[r] += reference.at(x, r);
          }
      }
    }
    hwy::SetSupportedTargetsForTest(0);
    EXPECT_GT(compared, 0);
    EXPECT_GT(edges[0], 0) << "the depth data has edges to find";
    EXPECT_GT(edges[1], 0) << "the normal data has creases to find";
    EXPECT_GT(edges[2], 0) << "the Sobel of the normals' x has edges to find";
  }
}

// An edge is a strength over the threshold, not at it, in the reference and on every SIMD
// target. A near plane at Z = 1 beside a far one at Z = 2 has a planar depth strength of
// exactly 0.5 on its last column (-(1 - 2 + 0.5) / 1); a 0 -> 0.125 step has a Sobel magnitude
// of exactly 0.5 (4 x 0.125) on both sides. No test image held a strength at the threshold,
// so `>` as `>=` survived every test (it was taken off mutate.sh's list).
TEST(Outline, AStrengthExactlyAtTheThresholdIsNoEdge) {
  constexpr int kWidth = 19, kHeight = 5, kStep = 9;
  Plane z(kWidth, kHeight), step(kWidth, kHeight);
  for (int y = 0; y < kHeight; ++y)
    for (int x = 0; x < kWidth; ++x) {
      z.at(x, y) = x < kStep ? 1.0f : 2.0f;
      step.at(x, y) = x < kStep ? 0.0f : 0.125f;
    }
  ASSERT_EQ(kernels::depth_edge_planar(z, kStep - 1, 2), 0.5f);
  ASSERT_EQ(kernels::sobel_magnitude(step, kStep - 1, 2), 0.5f);
  ASSERT_EQ(kernels::sobel_magnitude(step, kStep, 2), 0.5f);
  const float below = std::nextafter(0.5f, 0.0f);
  for (int64_t target : hwy::SupportedAndGeneratedTargets()) {
    hwy::SetSupportedTargetsForTest(target);
    for (int y = 0; y < kHeight; ++y) {
      Plane at(kWidth, 4), under(kWidth, 4);
      kernels::depth_edges_row_reference(z, y, 0.5f, at.row(0));
      kernels::depth_edges_row_simd(z, y, 0.5f, at.row(1));
      kernels::sobel_edges_row_reference(step, y, 0.5f, at.row(2));
      kernels::sobel_edges_row_simd(step, y, 0.5f, at.row(3));
      kernels::depth_edges_row_reference(z, y, below, under.row(0));
      kernels::depth_edges_row_simd(z, y, below, under.row(1));
      kernels::sobel_edges_row_reference(step, y, below, under.row(2));
      kernels::sobel_edges_row_simd(step, y, below, under.row(3));
      for (int r = 0; r < 4; ++r)
        for (int x = 0; x < kWidth; ++x) {
          const bool edge = r < 2 ? x == kStep - 1 : x == kStep - 1 || x == kStep;
          const char* what = r == 0   ? "depth reference"
                             : r == 1 ? "depth SIMD"
                             : r == 2 ? "Sobel reference"
                                      : "Sobel SIMD";
          EXPECT_EQ(at.at(x, r), 0.0f) << what << " at the threshold, x " << x << " y " << y
                                       << " on " << hwy::TargetName(target);
          EXPECT_EQ(under.at(x, r), edge ? 1.0f : 0.0f)
              << what << " just under the threshold, x " << x << " y " << y << " on "
              << hwy::TargetName(target);
        }
    }
  }
  hwy::SetSupportedTargetsForTest(0);
}

TEST(Outline, SimdSplatAndIdEdgesEqualTheReferenceOnEveryTarget) {
  for (int width : {7, 16, 33, 80}) {
    const int height = 40;
    Plane mask(width, height), widths(width, height), ids(width, height);
    unsigned seed = 11;
    auto random = [&] {
      seed = seed * 1664525u + 1013904223u;
      return float(seed >> 8) / float(1 << 24);
    };
    for (int y = 0; y < height; ++y)
      for (int x = 0; x < width; ++x) {
        mask.at(x, y) = random() < 0.08f ? 1.0f : 0.0f;
        widths.at(x, y) = 0.5f + 5.5f * random();  // as depth-scaled widths vary
        ids.at(x, y) = float((x / 6 + y / 5) % 4);
      }
    int compared = 0;
    for (int64_t target : hwy::SupportedAndGeneratedTargets()) {
      hwy::SetSupportedTargetsForTest(target);
      for (auto [y0, y1] : {std::pair{0, height}, std::pair{5, 17}}) {
        Plane simd(width, y1 - y0), reference(width, y1 - y0);
        kernels::splat_coverage_simd(mask, widths, 0, 6.0f, simd, y0, y1);
        kernels::splat_coverage(mask, widths, 0, 6.0f, reference, y0, y1);
        for (int y = y0; y < y1; ++y)
          for (int x = 0; x < width; ++x, ++compared)
            ASSERT_EQ(simd.at(x, y - y0), reference.at(x, y - y0))
                << "splat at " << x << "," << y << " width " << width << " on "
                << hwy::TargetName(target);
      }
      for (int y = 0; y < height; ++y) {
        Plane simd(width, 1), reference(width, 1);
        kernels::id_edges_row_simd(ids, y, simd.row(0));
        kernels::id_edges_row_reference(ids, y, reference.row(0));
        for (int x = 0; x < width; ++x, ++compared)
          ASSERT_EQ(simd.at(x, 0), reference.at(x, 0))
              << "id at " << x << "," << y << " width " << width << " on "
              << hwy::TargetName(target);
      }
    }
    hwy::SetSupportedTargetsForTest(0);
    EXPECT_GT(compared, 0);
  }
}

TEST(Outline, CoverageSplatIsTheMaximumOfDisks) {
  Plane mask(9, 9), widths(9, 9), coverage(9, 9);
  mask.at(4, 4) = 1;
  widths.fill(3.0f);
  kernels::splat_coverage(mask, widths, 0, 3.0f, coverage, 0, 9);
  EXPECT_EQ(coverage.at(4, 4), 1.0f);
  EXPECT_EQ(coverage.at(5, 4), 1.0f);                            // 2 - 1
  EXPECT_NEAR(coverage.at(5, 5), 2.0f - std::sqrt(2.0f), 1e-6);  // diagonal
  EXPECT_EQ(coverage.at(6, 4), 0.0f);
  // A strip of one row, from edges given as a window of rows 3..5.
  Plane window_mask(9, 3), window_widths(9, 3), part(9, 1);
  window_mask.at(4, 1) = 1;  // image row 4
  window_widths.fill(3.0f);
  kernels::splat_coverage(window_mask, window_widths, 3, 3.0f, part, 5, 6);
  EXPECT_EQ(part.at(4, 0), 1.0f);  // image (4, 5), one below the edge
  EXPECT_NEAR(part.at(5, 0), 2.0f - std::sqrt(2.0f), 1e-6);
}

}  // namespace
}  // namespace inkpass::nodes
