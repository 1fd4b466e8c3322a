#include "core/compare.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/parallel.h"
#include "support/test_support.h"

namespace inkpass {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr double kHuge = std::numeric_limits<double>::infinity();

Image constant_image(int width, int height, const std::vector<std::string>& channels, float value) {
  Image image(width, height);
  for (const auto& name : channels) image.add_channel(name).fill(value);
  return image;
}

// The largest double below v: the tightest threshold that v exceeds.
double just_below(double v) {
  return std::nextafter(v, 0.0);
}

// Only the fail level can trigger: nothing is ever over the warn threshold.
CompareThresholds fail_only() {
  CompareThresholds t;
  t.warn = kHuge;
  return t;
}

// 10x1 images of 0.5 where `b` has `differing` pixels at 0.75 (an error of exactly 0.25).
struct TenPixels {
  Image a = constant_image(10, 1, {"Y"}, 0.5f);
  Image b = constant_image(10, 1, {"Y"}, 0.5f);
  explicit TenPixels(int differing) {
    for (int x = 0; x < differing; ++x) b.plane("Y").at(x, 0) = 0.75f;
  }
  Verdict verdict(const CompareThresholds& t) const {
    return compare_images(a, b, {"Y"}, t).verdict;
  }
};

TEST(CompareImages, IdenticalImagesPassWithZeroError) {
  const Image a = test::make_gradient_image(37, 41, {"R", "G", "N.X"});
  const CompareResult r = compare_images(a, a, {"R", "G", "N.X"}, {});
  EXPECT_EQ(r.verdict, Verdict::pass);
  EXPECT_EQ(r.pixel_count, 37 * 41);
  EXPECT_EQ(r.max_error, 0.0);
  EXPECT_EQ(r.mean_error, 0.0);
  EXPECT_EQ(r.rms_error, 0.0);
  EXPECT_TRUE(std::isinf(r.psnr));
  EXPECT_EQ(r.warn_pixels, 0);
  EXPECT_EQ(r.fail_pixels, 0);
  ASSERT_EQ(r.channels.size(), 3u);
  EXPECT_EQ(r.channels[2].name, "N.X");
  // With no error anywhere the tie-break names the very first location.
  EXPECT_EQ(r.max_x, 0);
  EXPECT_EQ(r.max_y, 0);
  EXPECT_EQ(r.max_channel, 0);
}

TEST(CompareImages, MeanRmsAndPsnrAreIdiffs) {
  Image a = constant_image(4, 1, {"R", "G"}, 0.0f);
  Image b = constant_image(4, 1, {"R", "G"}, 0.0f);
  a.plane("R").at(1, 0) = 2.0f;  // peak 2; errors R = {0, 2, 0, 0}, G = 0
  b.plane("G").at(3, 0) = 1.0f;  // G = {0, 0, 0, 1}
  const CompareResult r = compare_images(a, b, {"R", "G"}, {});
  EXPECT_DOUBLE_EQ(r.channels[0].mean_error, 0.5);
  EXPECT_DOUBLE_EQ(r.channels[0].rms_error, 1.0);  // sqrt(4 / 4)
  EXPECT_DOUBLE_EQ(r.channels[1].mean_error, 0.25);
  EXPECT_DOUBLE_EQ(r.channels[1].rms_error, 0.5);  // sqrt(1 / 4)
  EXPECT_DOUBLE_EQ(r.mean_error, 3.0 / 8.0);
  EXPECT_DOUBLE_EQ(r.rms_error, std::sqrt(5.0 / 8.0));
  EXPECT_DOUBLE_EQ(r.psnr, 20.0 * std::log10(2.0 / std::sqrt(5.0 / 8.0)));
  EXPECT_EQ(r.max_error, 2.0);
  EXPECT_EQ(r.max_x, 1);
  EXPECT_EQ(r.max_channel, 0);
  EXPECT_EQ(r.channels[1].max_x, 3);
}

TEST(CompareImages, CountsFailingPixelsOnceButChannelsSeparately) {
  Image a = constant_image(3, 1, {"R", "G"}, 0.0f);
  Image b = constant_image(3, 1, {"R", "G"}, 0.0f);
  b.plane("R").at(0, 0) = 1.0f;
  b.plane("G").at(0, 0) = 1.0f;
  b.plane("G").at(1, 0) = 1.0f;
  const CompareResult r = compare_images(a, b, {"R", "G"}, {});
  EXPECT_EQ(r.fail_pixels, 2);
  EXPECT_EQ(r.warn_pixels, 2);
  EXPECT_EQ(r.channels[0].fail_count, 1);
  EXPECT_EQ(r.channels[1].fail_count, 2);
  EXPECT_EQ(r.channels[1].warn_count, 2);
  EXPECT_EQ(r.verdict, Verdict::failure);
}

TEST(CompareThresholdsTest, FailFlipsExactlyAtTheThreshold) {
  const TenPixels images(1);
  CompareThresholds t = fail_only();
  t.fail = 0.25;
  EXPECT_EQ(images.verdict(t), Verdict::pass);
  t.fail = just_below(0.25);
  EXPECT_EQ(images.verdict(t), Verdict::failure);
}

TEST(CompareThresholdsTest, WarnFlipsExactlyAtTheThreshold) {
  const TenPixels images(1);
  CompareThresholds t;
  t.fail = 1;
  t.warn = 0.25;
  EXPECT_EQ(images.verdict(t), Verdict::pass);
  t.warn = just_below(0.25);
  EXPECT_EQ(images.verdict(t), Verdict::warning);
}

TEST(CompareThresholdsTest, FailPercentFlipsExactlyAtThePercentage) {
  const TenPixels images(2);  // 20% of the pixels fail
  CompareThresholds t = fail_only();
  t.fail_percent = 20;
  EXPECT_EQ(images.verdict(t), Verdict::pass);
  t.fail_percent = just_below(20);
  EXPECT_EQ(images.verdict(t), Verdict::failure);
}

TEST(CompareThresholdsTest, WarnPercentFlipsExactlyAtThePercentage) {
  const TenPixels images(3);
  CompareThresholds t;
  t.fail = 1;
  t.warn_percent = 30;
  EXPECT_EQ(images.verdict(t), Verdict::pass);
  t.warn_percent = just_below(30);
  EXPECT_EQ(images.verdict(t), Verdict::warning);
}

TEST(CompareThresholdsTest, HardFailOverridesThePercentage) {
  const TenPixels images(1);
  CompareThresholds t = fail_only();
  t.fail_percent = 50;  // 10% failing is allowed...
  t.hard_fail = 0.25;
  EXPECT_EQ(images.verdict(t), Verdict::pass);
  t.hard_fail = just_below(0.25);  // ...but not one error above the hard limit
  EXPECT_EQ(images.verdict(t), Verdict::failure);
}

TEST(CompareThresholdsTest, HardWarnOverridesThePercentage) {
  const TenPixels images(1);
  CompareThresholds t;
  t.fail = 1;
  t.warn_percent = 50;
  t.hard_warn = 0.25;
  EXPECT_EQ(images.verdict(t), Verdict::pass);
  t.hard_warn = just_below(0.25);
  EXPECT_EQ(images.verdict(t), Verdict::warning);
}

TEST(CompareThresholdsTest, FailRelativeFlipsExactlyAtTheRatio) {
  Image a = constant_image(2, 1, {"Y"}, 1.0f);
  Image b = constant_image(2, 1, {"Y"}, 1.0f);
  b.plane("Y").at(0, 0) = 3.0f;  // |a-b| = 2, mean of |a|,|b| = 2: relative error 1
  CompareThresholds t = fail_only();
  t.fail = 0.5;
  EXPECT_EQ(compare_images(a, b, {"Y"}, t).verdict, Verdict::failure);
  t.fail_relative = 1;
  EXPECT_EQ(compare_images(a, b, {"Y"}, t).verdict, Verdict::pass);
  t.fail_relative = just_below(1);
  EXPECT_EQ(compare_images(a, b, {"Y"}, t).verdict, Verdict::failure);
}

TEST(CompareThresholdsTest, RelativeThresholdSparesLargeValuesOnly) {
  Image a = constant_image(2, 1, {"Y"}, 100.0f);
  Image b = constant_image(2, 1, {"Y"}, 100.0f);
  b.plane("Y").at(1, 0) = 101.0f;  // abs error 1, relative ~0.00995
  CompareThresholds t;
  t.fail = t.warn = 0.5;
  t.fail_relative = t.warn_relative = 0.01;
  const CompareResult spared = compare_images(a, b, {"Y"}, t);
  EXPECT_EQ(spared.verdict, Verdict::pass);
  EXPECT_EQ(spared.fail_pixels, 0);
  t.fail_relative = 0.009;
  const CompareResult failed = compare_images(a, b, {"Y"}, t);
  EXPECT_EQ(failed.verdict, Verdict::failure);
  EXPECT_EQ(failed.fail_pixels, 1);
}

TEST(CompareThresholdsTest, AllowFailuresFlipsAtTheCount) {
  const TenPixels images(2);
  CompareThresholds t;  // the defaults: any difference fails
  t.allow_failures = 2;
  EXPECT_EQ(images.verdict(t), Verdict::pass);
  t.allow_failures = 1;
  EXPECT_EQ(images.verdict(t), Verdict::failure);
}

TEST(CompareThresholdsTest, AllowFailuresDoesNotLiftHardFail) {
  const TenPixels images(1);
  CompareThresholds t;
  t.allow_failures = 5;
  t.hard_fail = 0.1;
  EXPECT_EQ(images.verdict(t), Verdict::failure);
}

TEST(CompareNonFinite, NanAgainstANumberFailsWhateverTheThresholds) {
  Image a = constant_image(4, 2, {"R", "G"}, 0.5f);
  Image b = constant_image(4, 2, {"R", "G"}, 0.5f);
  b.plane("G").at(2, 1) = kNaN;
  b.plane("R").at(3, 1) = 0.625f;
  CompareThresholds t;
  t.fail = t.warn = t.hard_fail = t.hard_warn = kHuge;
  t.fail_percent = t.warn_percent = 100;
  t.allow_failures = 1000;
  const CompareResult r = compare_images(a, b, {"R", "G"}, t);
  EXPECT_EQ(r.verdict, Verdict::failure);
  EXPECT_EQ(r.nonfinite_mismatches, 1);
  EXPECT_EQ(r.channels[1].nonfinite_mismatches, 1);
  EXPECT_EQ(r.channels[0].nonfinite_mismatches, 0);
  EXPECT_EQ(r.fail_pixels, 1);
  EXPECT_TRUE(std::isinf(r.max_error));
  EXPECT_EQ(r.max_x, 2);
  EXPECT_EQ(r.max_y, 1);
  EXPECT_EQ(r.max_channel, 1);
  // The mismatch is counted, not summed: the finite error stays measurable.
  EXPECT_DOUBLE_EQ(r.mean_error, 0.125 / 16.0);
  EXPECT_EQ(r.channels[0].max_error, 0.125);
}

TEST(CompareNonFinite, NanInBothImagesMatches) {
  Image a = constant_image(3, 1, {"Z"}, 1.0f);
  a.plane("Z").at(1, 0) = kNaN;
  const Image b = a;
  const CompareResult r = compare_images(a, b, {"Z"}, {});
  EXPECT_EQ(r.verdict, Verdict::pass);
  EXPECT_EQ(r.nonfinite_mismatches, 0);
  EXPECT_EQ(r.max_error, 0.0);
}

TEST(CompareNonFinite, InfinitiesMatchOnlyWithTheSameSign) {
  Image a = constant_image(3, 1, {"Z"}, kInf);
  Image b = constant_image(3, 1, {"Z"}, kInf);
  EXPECT_EQ(compare_images(a, b, {"Z"}, {}).verdict, Verdict::pass);
  b.plane("Z").at(0, 0) = -kInf;
  b.plane("Z").at(2, 0) = 7.0f;
  const CompareResult r = compare_images(a, b, {"Z"}, {});
  EXPECT_EQ(r.verdict, Verdict::failure);
  EXPECT_EQ(r.nonfinite_mismatches, 2);
  EXPECT_EQ(r.max_x, 0);
}

TEST(CompareMaxLocation, TiesGoToTheFirstPixelInScanlineOrder) {
  Image a = constant_image(5, 4, {"R", "G"}, 0.0f);
  const Image b = constant_image(5, 4, {"R", "G"}, 0.0f);
  a.plane("R").at(2, 1) = 0.5f;
  a.plane("G").at(0, 2) = 0.5f;
  a.plane("G").at(3, 0) = 0.5f;
  a.plane("G").at(4, 3) = 0.25f;
  const CompareResult r = compare_images(a, b, {"R", "G"}, {});
  EXPECT_EQ(r.channels[0].max_x, 2);
  EXPECT_EQ(r.channels[0].max_y, 1);
  EXPECT_EQ(r.channels[1].max_x, 3);
  EXPECT_EQ(r.channels[1].max_y, 0);
  EXPECT_EQ(r.max_x, 3);
  EXPECT_EQ(r.max_y, 0);
  EXPECT_EQ(r.max_channel, 1);
}

TEST(CompareMaxLocation, TiesWithinAPixelGoToTheFirstChannelCompared) {
  Image a = constant_image(2, 2, {"R", "G"}, 0.0f);
  const Image b = constant_image(2, 2, {"R", "G"}, 0.0f);
  a.plane("R").at(1, 1) = -0.5f;
  a.plane("G").at(1, 1) = 0.5f;
  EXPECT_EQ(compare_images(a, b, {"R", "G"}, {}).max_channel, 0);
  const CompareResult swapped = compare_images(a, b, {"G", "R"}, {});
  EXPECT_EQ(swapped.max_channel, 0);
  EXPECT_EQ(swapped.channels[0].name, "G");
}

TEST(CompareMaxLocation, TiesAcrossStripsGoToTheFirstStrip) {
  Image a = constant_image(8, 4 * kDefaultRowsPerTask, {"Y"}, 0.0f);
  const Image b = constant_image(8, 4 * kDefaultRowsPerTask, {"Y"}, 0.0f);
  a.plane("Y").at(6, 3 * kDefaultRowsPerTask + 1) = 0.5f;
  a.plane("Y").at(7, kDefaultRowsPerTask + 5) = 0.5f;
  a.plane("Y").at(1, 2 * kDefaultRowsPerTask) = 0.5f;
  const CompareResult r = compare_images(a, b, {"Y"}, {});
  EXPECT_EQ(r.max_x, 7);
  EXPECT_EQ(r.max_y, kDefaultRowsPerTask + 5);
}

TEST(CompareChannels, OnlyTheNamedChannelsAreCompared) {
  Image a = constant_image(3, 3, {"R", "G", "B"}, 0.25f);
  Image b = constant_image(3, 3, {"B", "G", "R"}, 0.25f);  // same set, other order
  b.plane("B").at(1, 1) = 1.0f;
  const CompareResult subset = compare_images(a, b, {"R", "G"}, {});
  EXPECT_EQ(subset.verdict, Verdict::pass);
  EXPECT_EQ(subset.channels.size(), 2u);
  EXPECT_EQ(compare_images(a, b, {"R", "G", "B"}, {}).verdict, Verdict::failure);
}

TEST(CompareChannels, RejectsMissingDuplicateAndMisSizedInput) {
  const Image a = constant_image(3, 2, {"R", "G"}, 0.0f);
  const Image b = constant_image(3, 2, {"R"}, 0.0f);
  const Image tall = constant_image(3, 3, {"R", "G"}, 0.0f);
  EXPECT_THROW(compare_images(a, b, {"G"}, {}), std::invalid_argument);
  EXPECT_THROW(compare_images(a, a, {"R", "R"}, {}), std::invalid_argument);
  EXPECT_THROW(compare_images(a, tall, {"R"}, {}), std::invalid_argument);
  EXPECT_THROW(difference_image(a, b, {"G"}), std::invalid_argument);
}

TEST(CompareThreads, ResultIsIdenticalForAnyThreadCount) {
  // Noise with a wide dynamic range, so any change in summation order would show in the
  // low bits of the means.
  const int width = 131, height = 7 * kDefaultRowsPerTask + 3;
  const std::vector<std::string> names = {"R", "G", "depth.Z"};
  Image a(width, height), b(width, height);
  std::mt19937 rng(1234);
  std::lognormal_distribution<float> value(0.0f, 3.0f);
  for (const auto& name : names) {
    Plane& pa = a.add_channel(name);
    Plane& pb = b.add_channel(name);
    for (int y = 0; y < height; ++y)
      for (int x = 0; x < width; ++x) {
        pa.at(x, y) = value(rng);
        pb.at(x, y) = pa.at(x, y) * (rng() % 3 == 0 ? 1.0f + value(rng) * 1e-3f : 1.0f);
      }
  }
  CompareThresholds t;
  t.fail = 0.01;
  t.warn = 0.001;
  t.fail_relative = 0.0005;

  set_thread_count(1);
  const CompareResult one = compare_images(a, b, names, t);
  set_thread_count(2);
  const CompareResult two = compare_images(a, b, names, t);
  set_thread_count(0);
  const CompareResult all = compare_images(a, b, names, t);
  EXPECT_EQ(one, two);
  EXPECT_EQ(one, all);

  // A serial reference for the exact parts of the result.
  int64_t fail_pixels = 0;
  double max_error = 0;
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      bool failed = false;
      for (const auto& name : names) {
        const double va = a.plane(name).at(x, y), vb = b.plane(name).at(x, y);
        const double err = std::fabs(va - vb);
        max_error = std::max(max_error, err);
        failed |= err > t.fail && err / ((va + vb) / 2) > t.fail_relative;
      }
      fail_pixels += failed ? 1 : 0;
    }
  EXPECT_GT(fail_pixels, 0);
  EXPECT_EQ(one.fail_pixels, fail_pixels);
  EXPECT_EQ(one.max_error, max_error);
}

TEST(CompareDifferenceImage, HoldsSignedOrAbsoluteScaledDifferences) {
  Image a = constant_image(2, 1, {"R", "G"}, 0.5f);
  Image b = constant_image(2, 1, {"G", "R"}, 0.5f);
  b.plane("R").at(0, 0) = 0.75f;
  a.plane("G").at(1, 0) = 1.5f;
  a.plane("R").at(1, 0) = kNaN;
  b.plane("R").at(1, 0) = kNaN;

  const Image signed_diff = difference_image(a, b, {"R", "G"});
  EXPECT_EQ(signed_diff.channel_names(), (std::vector<std::string>{"R", "G"}));
  EXPECT_EQ(signed_diff.plane("R").at(0, 0), -0.25f);
  EXPECT_EQ(signed_diff.plane("R").at(1, 0), 0.0f);  // NaN matches NaN
  EXPECT_EQ(signed_diff.plane("G").at(1, 0), 1.0f);

  const Image abs_diff = difference_image(a, b, {"R"}, {.absolute = true, .scale = 4.0f});
  EXPECT_EQ(abs_diff.channel_names(), (std::vector<std::string>{"R"}));
  EXPECT_EQ(abs_diff.plane("R").at(0, 0), 1.0f);
}

TEST(CompareVerdict, NamesAreIdiffs) {
  EXPECT_STREQ(to_string(Verdict::pass), "PASS");
  EXPECT_STREQ(to_string(Verdict::warning), "WARNING");
  EXPECT_STREQ(to_string(Verdict::failure), "FAILURE");
}

}  // namespace
}  // namespace inkpass
