// CelShade (method.md §2): the paper's formulas on hand-computed values, the HSL conversions
// against OpenCV's cvtColor(RGB2HLS), SIMD against the scalar reference on every target,
// idempotence, band edges of a set width in pixels, and banding the light times albedo.

#include <gtest/gtest.h>
#include <hwy/targets.h>

#include <opencv2/imgproc.hpp>
#include <random>

#include "core/image.h"
#include "graph/engine.h"
#include "nodes/cel_kernels.h"
#include "nodes/node_test_support.h"
#include "support/test_support.h"

namespace inkpass::nodes::kernels {
namespace {

CelParams::Quantizer quantizer(int shades, bool nearest = true, float softness = 0) {
  return {shades, nearest, softness};
}

TEST(CelShade, QuantizersFollowThePaperAndBlender) {
  // nearest: floor(c n + 0.5) / n; floor: floor(c n) / n (Blender's Posterize).
  EXPECT_FLOAT_EQ(quantize_reference(0.30f, quantizer(4)), 0.25f);
  EXPECT_FLOAT_EQ(quantize_reference(0.40f, quantizer(4)), 0.5f);
  EXPECT_FLOAT_EQ(quantize_reference(0.40f, quantizer(4, false)), 0.25f);
  EXPECT_FLOAT_EQ(quantize_reference(0.99f, quantizer(4, false)), 0.75f);
  EXPECT_FLOAT_EQ(quantize_reference(1.0f, quantizer(4)), 1.0f);
  EXPECT_FLOAT_EQ(quantize_reference(0.0f, quantizer(4)), 0.0f);
  EXPECT_FLOAT_EQ(quantize_reference(0.3f, quantizer(0)), 0.3f);  // 0 shades: unchanged
  // Soft edges: continuous and monotonic, equal to the hard steps away from the edges.
  float previous = -1;
  for (int i = 0; i <= 1000; ++i) {
    float c = float(i) / 1000;
    float v = quantize_reference(c, quantizer(4, true, 0.2f));
    EXPECT_GE(v, previous - 1e-6f) << c;
    if (i > 0) {
      EXPECT_LE(v - previous, 0.25f * 0.2f) << "a jump at " << c;
    }

    previous = v;
  }
  EXPECT_FLOAT_EQ(quantize_reference(0.25f, quantizer(4, true, 0.2f)), 0.25f);  // band centre
}

TEST(CelShade, HslOfHandComputedColours) {
  Hsl orange = rgb_to_hsl(1.0f, 0.5f, 0.0f);  // H = 30 deg, S = 1, L = 0.5
  EXPECT_FLOAT_EQ(orange.h * 60, 30.0f);
  EXPECT_FLOAT_EQ(orange.s, 1.0f);
  EXPECT_FLOAT_EQ(orange.l, 0.5f);
  Hsl teal = rgb_to_hsl(0.2f, 0.6f, 0.6f);  // H = 180, L = 0.4, S = 0.4 / 0.8
  EXPECT_NEAR(teal.h * 60, 180.0f, 1e-4);
  EXPECT_FLOAT_EQ(teal.l, 0.4f);
  EXPECT_FLOAT_EQ(teal.s, 0.5f);
  Hsl grey = rgb_to_hsl(0.3f, 0.3f, 0.3f);
  EXPECT_EQ(grey.h, 0.0f);
  EXPECT_EQ(grey.s, 0.0f);
  EXPECT_EQ(rgb_to_hsl(1, 1, 1).s, 0.0f);  // S = 0 where L is 1
}

TEST(CelShade, HslRoundTripsAndMatchesOpenCv) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> unit(0, 1);
  cv::Mat rgb(1, 10000, CV_32FC3);
  for (int i = 0; i < rgb.cols; ++i) rgb.at<cv::Vec3f>(0, i) = {unit(rng), unit(rng), unit(rng)};
  cv::Mat hls;
  cv::cvtColor(rgb, hls, cv::COLOR_RGB2HLS);  // float: H in degrees, L, S in [0, 1]
  for (int i = 0; i < rgb.cols; ++i) {
    cv::Vec3f c = rgb.at<cv::Vec3f>(0, i);
    Hsl hsl = rgb_to_hsl(c[0], c[1], c[2]);
    cv::Vec3f o = hls.at<cv::Vec3f>(0, i);
    EXPECT_NEAR(hsl.l, o[1], 1e-5) << i;
    EXPECT_NEAR(hsl.s, o[2], 1e-4) << i;
    float dh = std::fabs(hsl.h * 60 - o[0]);
    EXPECT_LT(std::min(dh, 360 - dh), 2e-2) << i;
    auto back = hsl_to_rgb(hsl);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(back[size_t(k)], c[k], 2e-6) << i;
  }
}

struct Rows {
  Plane r{1000, 1}, g{1000, 1}, b{1000, 1}, a{1000, 1};
  CelRow row(const Plane* alpha = nullptr) const {
    CelRow in;
    in.r = r.row(0), in.g = g.row(0), in.b = b.row(0), in.a = (alpha ? alpha : &a)->row(0);
    return in;
  }
};

Rows random_rows(unsigned seed) {
  Rows rows;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> colour(-0.1f, 1.3f), coverage(0, 1);
  for (int x = 0; x < 1000; ++x) {
    float alpha = x % 10 == 0 ? 0.0f : x % 10 == 1 ? 1.0f : coverage(rng);
    rows.a.at(x, 0) = alpha;
    rows.r.at(x, 0) = colour(rng) * alpha;
    rows.g.at(x, 0) = colour(rng) * alpha;
    rows.b.at(x, 0) = x % 7 == 0 ? rows.r.at(x, 0) : colour(rng) * alpha;  // ties between channels
  }
  return rows;
}

std::vector<CelParams> parameter_sets() {
  std::vector<CelParams> sets;
  for (bool hsl : {true, false})
    for (bool srgb : {true, false})
      for (float softness : {0.0f, 0.2f}) {
        CelParams p;
        p.hsl = hsl;
        p.srgb = srgb;
        p.min_lightness = softness > 0 ? 0.1f : 0.0f;
        p.rgb = quantizer(4, srgb, softness);
        p.saturation = quantizer(3, true, softness);
        p.lightness = quantizer(5, !srgb, softness);
        p.gain = softness > 0 ? 1.7f : 1.0f;
        sets.push_back(p);
      }
  return sets;
}

TEST(CelShade, SimdMatchesTheReferenceOnEveryTarget) {
  Rows in = random_rows(11);
  int compared = 0;
  for (int64_t target : hwy::SupportedAndGeneratedTargets()) {
    hwy::SetSupportedTargetsForTest(target);
    for (const CelParams& p : parameter_sets()) {
      Rows simd, reference;
      cel_rows_simd(in.row(), simd.r.row(0), simd.g.row(0), simd.b.row(0), 1000, p);
      cel_rows_reference(in.row(), reference.r.row(0), reference.g.row(0), reference.b.row(0), 1000,
                         p);
      // Highway's exp/log differ from libm's pow in the last bits (measured: 3e-7 at most);
      // where that moves a value across a hard band edge the two differ by a band, which
      // a few of 1000 random pixels may do.
      int band_flips = 0;
      for (const auto& [s, r] :
           {std::pair{&simd.r, &reference.r}, {&simd.g, &reference.g}, {&simd.b, &reference.b}})
        for (int x = 0; x < 1000; ++x) {
          float diff = std::fabs(s->at(x, 0) - r->at(x, 0));
          if (diff > 2e-6f) ++band_flips;
          ++compared;
        }
      EXPECT_LE(band_flips, 3) << hwy::TargetName(target) << " hsl=" << p.hsl << " srgb=" << p.srgb
                               << " softness=" << p.rgb.softness;
    }
  }
  hwy::SetSupportedTargetsForTest(0);
  EXPECT_GT(compared, 0);
}

TEST(CelShade, CelOfCelIsCel) {
  for (const CelParams& p : parameter_sets()) {
    if (p.rgb.softness > 0) continue;  // soft edges are not idempotent by design
    Rows in = random_rows(3), once, twice;
    cel_rows_reference(in.row(), once.r.row(0), once.g.row(0), once.b.row(0), 1000, p);
    cel_rows_reference(once.row(&in.a), twice.r.row(0), twice.g.row(0), twice.b.row(0), 1000, p);
    for (int x = 0; x < 1000; ++x) {
      EXPECT_NEAR(twice.r.at(x, 0), once.r.at(x, 0), 1e-5)
          << x << " hsl=" << p.hsl << " srgb=" << p.srgb;
      EXPECT_NEAR(twice.g.at(x, 0), once.g.at(x, 0), 1e-5) << x;
      EXPECT_NEAR(twice.b.at(x, 0), once.b.at(x, 0), 1e-5) << x;
    }
  }
}

TEST(CelShade, PremultipliedColourIsBandedUnpremultiplied) {
  CelParams p;
  p.hsl = false;
  p.srgb = false;
  p.rgb = quantizer(4);
  Plane r(1, 1), g(1, 1), b(1, 1), a(1, 1), out_r(1, 1), out_g(1, 1), out_b(1, 1);
  a.at(0, 0) = 0.5f;
  r.at(0, 0) = 0.5f * 0.3f;  // unpremultiplied 0.3 -> 0.25, premultiplied again
  g.at(0, 0) = 0.5f * 0.4f;  // 0.4 -> 0.5
  b.at(0, 0) = 0.5f * 2.0f;  // clamped to 1
  CelRow in;
  in.r = r.row(0), in.g = g.row(0), in.b = b.row(0), in.a = a.row(0);
  cel_rows_reference(in, out_r.row(0), out_g.row(0), out_b.row(0), 1, p);
  EXPECT_FLOAT_EQ(out_r.at(0, 0), 0.125f);
  EXPECT_FLOAT_EQ(out_g.at(0, 0), 0.25f);
  EXPECT_FLOAT_EQ(out_b.at(0, 0), 0.5f);
}

// The per-pixel pieces of softness_px and albedo: the values, the band-edge widths from
// their gradients and the banding with those widths, SIMD against the reference.
TEST(CelShade, ValuesEdgesAndAlbedoSimdMatchTheReferenceOnEveryTarget) {
  constexpr int kWidth = 1000, kPad = 16;
  Rows in = random_rows(17);
  Rows albedo = random_rows(18);
  std::mt19937 rng(19);
  std::uniform_real_distribution<float> unit(0, 1);
  // Three value rows and three usable rows, padded: one float of padding read each side.
  Plane value(kWidth + 2 * kPad, 3), usable(kWidth + 2 * kPad, 3), edge(kWidth, 1);
  for (int k = 0; k < 3; ++k)
    for (int x = 0; x < value.width(); ++x) {
      const bool inside = x >= kPad && x < kPad + kWidth;
      value.at(x, k) = unit(rng);
      usable.at(x, k) = inside && x % 5 != 0 ? 1.0f : 0.0f;
    }
  EdgeRows rows{};
  for (int k = 0; k < 3; ++k) {
    rows.value[k] = value.row(k) + kPad;
    rows.usable[k] = usable.row(k) + kPad;
  }
  band_edge_row_reference(rows, kWidth, 4, 0.02f, 1.5f, edge.row(0));
  int compared = 0;
  for (int64_t target : hwy::SupportedAndGeneratedTargets()) {
    hwy::SetSupportedTargetsForTest(target);
    Plane simd_edge(kWidth, 1);
    band_edge_row_simd(rows, kWidth, 4, 0.02f, 1.5f, simd_edge.row(0));
    for (int x = 0; x < kWidth; ++x) {
      EXPECT_NEAR(simd_edge.at(x, 0), edge.at(x, 0), 1e-6f * edge.at(x, 0))
          << hwy::TargetName(target) << " x=" << x;
      ++compared;
    }
    for (CelParams p : parameter_sets()) {
      CelRow row = in.row();
      row.albedo = {albedo.r.row(0), albedo.g.row(0), albedo.b.row(0)};
      row.edge = {edge.row(0), edge.row(0), edge.row(0)};
      Plane simd_values(kWidth, 3), reference_values(kWidth, 3);
      cel_values_row_simd(row, kWidth, p,
                          {simd_values.row(0), simd_values.row(1), simd_values.row(2)});
      cel_values_row_reference(
          row, kWidth, p,
          {reference_values.row(0), reference_values.row(1), reference_values.row(2)});
      Rows simd, reference, given_values;
      cel_rows_simd(row, simd.r.row(0), simd.g.row(0), simd.b.row(0), kWidth, p);
      cel_rows_reference(row, reference.r.row(0), reference.g.row(0), reference.b.row(0), kWidth,
                         p);
      // The values handed in (as softness_px does) give the same bands as computing them.
      CelRow with_values = row;
      with_values.values = {simd_values.row(0), simd_values.row(1), simd_values.row(2)};
      cel_rows_simd(with_values, given_values.r.row(0), given_values.g.row(0),
                    given_values.b.row(0), kWidth, p);
      for (int x = 0; x < kWidth; ++x) {
        if (in.a.at(x, 0) > 0) {
          EXPECT_EQ(given_values.g.at(x, 0), simd.g.at(x, 0)) << x;
        }
      }
      for (int x = 0; x < kWidth; ++x) {
        // rgb: the encoded colour. hsl: L, and the colour H', S, L stand for (H' and S are
        // ill-conditioned where chroma or 1 - |2L - 1| is near 0: a last-bit difference in
        // the sRGB curve moves them far there, but not the colour).
        std::array<float, 3> s{simd_values.at(x, 0), simd_values.at(x, 1), simd_values.at(x, 2)};
        std::array<float, 3> r{reference_values.at(x, 0), reference_values.at(x, 1),
                               reference_values.at(x, 2)};
        if (p.hsl) {
          EXPECT_NEAR(s[2], r[2], 2e-6f) << hwy::TargetName(target) << " x=" << x;
          s = hsl_to_rgb({s[0], s[1], s[2]});
          r = hsl_to_rgb({r[0], r[1], r[2]});
        }
        for (int k = 0; k < 3; ++k)
          EXPECT_NEAR(s[size_t(k)], r[size_t(k)], 2e-6f)
              << hwy::TargetName(target) << " hsl=" << p.hsl << " x=" << x;
        // Soft edges everywhere: no band flips, only the sRGB curves' last bits.
        EXPECT_NEAR(simd.r.at(x, 0), reference.r.at(x, 0), 2e-5f) << x;
        EXPECT_NEAR(simd.g.at(x, 0), reference.g.at(x, 0), 2e-5f) << x;
        EXPECT_NEAR(simd.b.at(x, 0), reference.b.at(x, 0), 2e-5f) << x;
        compared += 3;
      }
    }
  }
  hwy::SetSupportedTargetsForTest(0);
  EXPECT_GT(compared, 0);
}

TEST(CelShade, BandEdgeWidthFollowsTheGradient) {
  // Value rows of slope 0.01 a pixel in x, none in y: |grad| = 0.01, so 2 px over 4 bands is
  // 2 * 4 * 0.01 = 0.08 of a band; one-sided at an unusable neighbour, the same slope.
  constexpr int kPad = 16, kWidth = 16;
  Plane value(kWidth + 2 * kPad, 3), usable(kWidth + 2 * kPad, 3), edge(kWidth, 1);
  for (int k = 0; k < 3; ++k)
    for (int x = 0; x < value.width(); ++x) {
      value.at(x, k) = 0.01f * float(x);
      usable.at(x, k) = x >= kPad && x < kPad + kWidth && x != kPad + 5 ? 1.0f : 0.0f;
    }
  EdgeRows rows{};
  for (int k = 0; k < 3; ++k) {
    rows.value[k] = value.row(k) + kPad;
    rows.usable[k] = usable.row(k) + kPad;
  }
  band_edge_row_reference(rows, kWidth, 4, 0.0f, 2.0f, edge.row(0));
  for (int x = 0; x < kWidth; ++x) EXPECT_NEAR(edge.at(x, 0), 0.08f, 1e-5f) << x;
  band_edge_row_reference(rows, kWidth, 4, 0.5f, 2.0f, edge.row(0));  // softness: a floor
  EXPECT_FLOAT_EQ(edge.at(3, 0), 0.5f);
  band_edge_row_reference(rows, kWidth, 4, 0.0f, 1000.0f, edge.row(0));  // at most a band
  EXPECT_FLOAT_EQ(edge.at(3, 0), 1.0f);
  for (int k = 0; k < 3; ++k) std::fill_n(value.row(k), value.width(), 0.3f);  // flat
  band_edge_row_reference(rows, kWidth, 4, 0.0f, 2.0f, edge.row(0));
  EXPECT_FLOAT_EQ(edge.at(3, 0), kMinEdgeWidth);
}

// Runs one CelShade over `aovs` (written as a float EXR) with `inputs` and `params` (JSON
// members), through the engine; returns its output.
std::shared_ptr<const Image> run_cel(const Image& aovs, const std::string& inputs,
                                     const std::string& params) {
  test::ScratchDir dir;
  test::write_float_exr(aovs, dir.file("aovs.exr"));
  const std::string text = R"({"format": "inkpass-graph", "version": 1, "nodes": {
    "r": {"type": "Read", "params": {"path": "aovs.exr"}},
    "cel": {"type": "CelShade", "inputs": {)" +
                           inputs + R"(}, "params": {)" + params + R"(}},
    "out": {"type": "Write", "inputs": {"image": "cel"}, "params": {"path": "o.exr", "type": "float"}}}})";
  graph::Cache cache;
  return test::run_graph(text, dir.file("g.jsonc"), "cel", cache);
}

// Pixels of row y whose value is not on a band level (k / 4, within 1e-4): the band edges'
// transition pixels.
int transition_pixels(const Plane& p, int y) {
  int count = 0;
  for (int x = 0; x < p.width(); ++x) {
    const float t = p.at(x, y) * 4;
    if (std::fabs(t - std::round(t)) > 4e-4f) ++count;
  }
  return count;
}

// A grey ramp of one slope in the top rows and a slope 4x gentler below, 4 lightness bands
// (linear encoding, so L is the value): softness_px gives each edge the same width in pixels
// on both; softness, in value units, one 4x wider on the gentle ramp.
TEST(CelShade, SoftnessPxSpansThePixelsAskedForAtAnySlope) {
  constexpr int kWidth = 400;
  Image ramp(kWidth, 8);
  for (const char* c : {"R", "G", "B"}) {
    Plane& p = ramp.add_channel(c);
    for (int y = 0; y < 8; ++y)
      for (int x = 0; x < kWidth; ++x)
        p.at(x, y) = y < 4 ? 0.0025f * (float(x) + 0.3f) : 0.3f + 0.000625f * (float(x) + 0.3f);
  }
  const std::string base = R"("encoding": "linear", "shades_s": 0, "shades_l": 4, )";
  auto px = run_cel(ramp, R"("image": "r.beauty")", base + R"("softness_px": 2)");
  // Steep: edges at L = 0.125, 0.375, 0.625, 0.875 (nearest), all four inside the ramp's
  // 0..1; gentle: L 0.3..0.55, one edge (0.375).
  const int steep = transition_pixels(px->plane("R"), 1),
            gentle = transition_pixels(px->plane("R"), 6);
  // A smoothstep 2 px wide, off the pixel grid by 0.3 px: 2 pixels between the bands.
  EXPECT_EQ(steep, 4 * 2);
  EXPECT_EQ(gentle, 2);
  auto value = run_cel(ramp, R"("image": "r.beauty")", base + R"("softness": 0.1)");
  const int steep_v = transition_pixels(value->plane("R"), 1),
            gentle_v = transition_pixels(value->plane("R"), 6);
  EXPECT_GE(gentle_v, 3 * (steep_v / 4)) << "value units: wider where lightness changes slowly";
}

// With albedo linked the image is the light: out = q(light / A) * albedo, albedo
// premultiplied. A white surface lit above 1 keeps its colour (no clip to white), a
// checker texture stays a checker inside a band, and the coverage becomes A.
TEST(CelShade, BandsTheLightTimesAlbedo) {
  constexpr int kWidth = 32;
  Image aovs(kWidth, 4);
  Plane& a = aovs.add_channel("A");
  for (const char* c : {"R", "G", "B"}) aovs.add_channel(c);
  for (const char* c : {"light.R", "light.G", "light.B"}) aovs.add_channel(c);
  for (const char* c : {"albedo.R", "albedo.G", "albedo.B"}) aovs.add_channel(c);
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < kWidth; ++x) {
      const float coverage = x == 0 ? 0.0f : x == 1 ? 0.5f : 1.0f;
      const float light = y == 0 ? 1.4f : 0.05f * float(x);
      const float albedo = y == 0 ? 0.9f : (x / 2 + y) % 2 ? 0.8f : 0.2f;  // a checker
      a.at(x, y) = coverage;
      for (const char* c : {"light.R", "light.G", "light.B"})
        aovs.plane(c).at(x, y) = light * coverage;
      for (const char* c : {"albedo.R", "albedo.G", "albedo.B"})
        aovs.plane(c).at(x, y) = albedo * coverage;
      for (const char* c : {"R", "G", "B"}) aovs.plane(c).at(x, y) = light * albedo * coverage;
    }
  const std::string inputs = R"("image": "r.light", "albedo": "r.albedo", "alpha": "r.beauty")";
  auto out = run_cel(aovs, inputs, R"("encoding": "linear", "shades_s": 0, "shades_l": 4)");
  ASSERT_TRUE(out->has_channel("A")) << "the coverage becomes A";
  for (int x = 0; x < kWidth; ++x) {
    EXPECT_FLOAT_EQ(out->plane("A").at(x, 0), a.at(x, 0));
    EXPECT_NEAR(out->plane("G").at(x, 0), 0.9f * a.at(x, 0), 1e-6f) << "white surface, x=" << x;
    for (int y = 1; y < 4; ++y) {
      const float banded = std::floor(std::min(1.0f, 0.05f * float(x)) * 4 + 0.5f) / 4;
      EXPECT_NEAR(out->plane("R").at(x, y), banded * aovs.plane("albedo.R").at(x, y), 1e-6f)
          << x << "," << y;
    }
  }
  // Exposure: 1.4 at -1 stop is 0.7, banded to 0.75.
  auto darker = run_cel(aovs, inputs,
                        R"("encoding": "linear", "shades_s": 0, "shades_l": 4, "exposure": -1)");
  EXPECT_NEAR(darker->plane("B").at(10, 0), 0.75f * 0.9f, 1e-6f);
}

}  // namespace
}  // namespace inkpass::nodes::kernels
