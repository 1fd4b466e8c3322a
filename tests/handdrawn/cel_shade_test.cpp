// CelShade (method.md §2): the paper's formulas on hand-computed values, the HSL conversions
// against OpenCV's cvtColor(RGB2HLS), SIMD against the scalar reference on every target,
// and idempotence.

#include <gtest/gtest.h>
#include <hwy/targets.h>

#include <opencv2/imgproc.hpp>
#include <random>

#include "core/image.h"
#include "nodes/cel_kernels.h"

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
      cel_rows_simd(in.r.row(0), in.g.row(0), in.b.row(0), in.a.row(0), simd.r.row(0),
                    simd.g.row(0), simd.b.row(0), 1000, p);
      cel_rows_reference(in.r.row(0), in.g.row(0), in.b.row(0), in.a.row(0), reference.r.row(0),
                         reference.g.row(0), reference.b.row(0), 1000, p);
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
    cel_rows_reference(in.r.row(0), in.g.row(0), in.b.row(0), in.a.row(0), once.r.row(0),
                       once.g.row(0), once.b.row(0), 1000, p);
    cel_rows_reference(once.r.row(0), once.g.row(0), once.b.row(0), in.a.row(0), twice.r.row(0),
                       twice.g.row(0), twice.b.row(0), 1000, p);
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
  cel_rows_reference(r.row(0), g.row(0), b.row(0), a.row(0), out_r.row(0), out_g.row(0),
                     out_b.row(0), 1, p);
  EXPECT_FLOAT_EQ(out_r.at(0, 0), 0.125f);
  EXPECT_FLOAT_EQ(out_g.at(0, 0), 0.25f);
  EXPECT_FLOAT_EQ(out_b.at(0, 0), 0.5f);
}

}  // namespace
}  // namespace inkpass::nodes::kernels
