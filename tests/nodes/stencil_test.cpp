// The stencil nodes (Blur: cv::GaussianBlur, Dilate/Erode: cv::dilate/cv::erode, each on a
// strip's rows of the whole image) against their scalar references in nodes/, run strip by
// strip through the node's run_rows exactly as the engine does, plus the properties a blur
// and a morphology must have whatever their implementation.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>
#include <sstream>
#include <string>

#include "core/image.h"
#include "nodes/kernels.h"
#include "nodes/node_test_support.h"

namespace inkpass {
namespace {

namespace k = nodes::kernels;

struct Size {
  int width, height;
};
// Ordinary images, thin ones, and images smaller than the kernels (sigma 7: 43 taps).
constexpr Size kSizes[] = {{67, 45}, {130, 9}, {5, 3}, {1, 1}, {1, 50}, {50, 1}};
// Strips of 32 rows (the engine's), 7 (many strip edges) and the whole image at once.
constexpr int kStrips[] = {32, 7, 100000};

Plane random_plane(int width, int height, float lo, float hi, uint32_t seed) {
  std::mt19937 rng(seed);
  Plane p(width, height);
  test::fill_uniform(p, lo, hi, rng);
  return p;
}

Plane run_blur(double sigma, const Plane& in, int strip) {
  auto node = test::make_node("Blur", {{"sigma_px", sigma}});
  test::infer_node(*node, {graph::ImageFormat{in.width(), in.height(), {"Y"}}});
  return test::run_stencil(*node, test::one_channel_image(in), strip).plane("Y");
}

Plane run_morphology(bool dilate, int radius, const Plane& in, int strip) {
  auto node = test::make_node(dilate ? "Dilate" : "Erode", {{"radius_px", radius}});
  test::infer_node(*node, {graph::ImageFormat{in.width(), in.height(), {"Y"}}});
  return test::run_stencil(*node, test::one_channel_image(in), strip).plane("Y");
}

double max_abs_difference(const Plane& a, const Plane& b) {
  double worst = 0;
  for (int y = 0; y < a.height(); ++y)
    for (int x = 0; x < a.width(); ++x)
      worst = std::max(worst, std::abs(double(a.at(x, y)) - double(b.at(x, y))));
  return worst;
}

// OpenCV blurs CV_32F with float weights and float sums, the reference with double weights and
// double sums: on values in [-1, 1] they differ by at most 1.2e-7 (measured over every case
// below, 2026-12-15). Tolerance 1e-6 absolute (about 8 ulp of 1).
constexpr double kBlurTolerance = 1e-6;

TEST(KernelBlur, MatchesTheReferenceForEverySigmaSizeAndStrip) {
  double worst = 0;
  for (double sigma : {0.5, 2.0, 7.0}) {
    for (Size size : kSizes) {
      const Plane in = random_plane(size.width, size.height, -1.0f, 1.0f, 17);
      Plane reference(size.width, size.height);
      k::gaussian_blur_reference(in, reference, sigma);
      for (int strip : kStrips) {
        const Plane out = run_blur(sigma, in, strip);
        const double d = max_abs_difference(out, reference);
        worst = std::max(worst, d);
        EXPECT_LE(d, kBlurTolerance) << "sigma " << sigma << ", " << size.width << "x"
                                     << size.height << ", strips of " << strip << " rows";
      }
    }
  }
  std::ostringstream text;
  text << worst;
  RecordProperty("max_abs_difference", text.str());
}

// Whatever the strips, the node gives the whole-image result: strips read their real
// neighbours above and below (what makes the output independent of --threads).
TEST(KernelBlur, StripsGiveTheWholeImageResultBitForBit) {
  const Plane in = random_plane(83, 70, 0.0f, 1.0f, 3);
  for (double sigma : {0.5, 2.0, 7.0}) {
    const Plane whole = run_blur(sigma, in, 100000);
    for (int strip : {1, 7, 32}) {
      const Plane strips = run_blur(sigma, in, strip);
      for (int y = 0; y < in.height(); ++y)
        for (int x = 0; x < in.width(); ++x)
          ASSERT_TRUE(test::same_bits(strips.at(x, y), whole.at(x, y)))
              << "sigma " << sigma << ", strips of " << strip << " at (" << x << ", " << y << ")";
    }
  }
}

// The weights sum to 1 (in float: within a few ulp), so a constant stays that constant:
// measured at most 2 ulp off (2026-12-15); tolerance 8 ulp.
TEST(KernelBlur, ConstantImageStaysConstant) {
  int64_t worst = 0;
  for (double sigma : {0.5, 2.0, 7.0}) {
    for (Size size : {Size{40, 37}, Size{5, 3}}) {
      for (float c : {0.7f, -3.0f, 1000.0f}) {
        Plane in(size.width, size.height);
        in.fill(c);
        const Plane out = run_blur(sigma, in, 32);
        for (int y = 0; y < size.height; ++y)
          for (int x = 0; x < size.width; ++x)
            worst = std::max(worst, test::ulp_distance(out.at(x, y), c));
        for (int y = 0; y < size.height; ++y)
          for (int x = 0; x < size.width; ++x)
            ASSERT_LE(test::ulp_distance(out.at(x, y), c), 8)
                << "sigma " << sigma << ", value " << c << " at (" << x << ", " << y
                << "): " << out.at(x, y);
      }
    }
  }
  RecordProperty("max_ulp", std::to_string(worst));
}

// Energy: away from the edges (content at least one kernel radius inside, so clamp-to-edge
// never duplicates any of it) a blur only moves value around, the sum stays.
TEST(KernelBlur, PreservesTheMean) {
  for (double sigma : {0.5, 2.0, 7.0}) {
    const int margin = k::gaussian_radius(sigma);
    const int w = 2 * margin + 40, h = 2 * margin + 30;
    std::mt19937 rng(9);
    std::uniform_real_distribution<float> value(0.0f, 1.0f);
    Plane in(w, h);
    double before = 0;
    for (int y = margin; y < h - margin; ++y)
      for (int x = margin; x < w - margin; ++x) before += in.at(x, y) = value(rng);
    const Plane out = run_blur(sigma, in, 32);
    double after = 0;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) after += out.at(x, y);
    EXPECT_NEAR(after / before, 1.0, 1e-5) << "sigma " << sigma;
    // And it did blur: the peak went down.
    EXPECT_LT(max_abs_difference(out, Plane(w, h)), max_abs_difference(in, Plane(w, h)));
  }
}

TEST(KernelBlur, SigmaZeroIsIdentity) {
  const Plane in = random_plane(31, 20, -1.0f, 1.0f, 4);
  const Plane out = run_blur(0.0, in, 7);
  for (int y = 0; y < in.height(); ++y)
    for (int x = 0; x < in.width(); ++x) ASSERT_TRUE(test::same_bits(out.at(x, y), in.at(x, y)));
}

// Grey-level morphology is a max/min of input values: OpenCV and the reference must agree
// exactly, strips included.
TEST(KernelMorphology, DilateAndErodeMatchTheReferenceExactly) {
  for (bool dilate : {true, false}) {
    for (int radius = 0; radius <= 4; ++radius) {
      for (Size size : kSizes) {
        const Plane in = random_plane(size.width, size.height, -2.0f, 2.0f, 23);
        Plane reference(size.width, size.height);
        k::morphology_reference(in, reference, radius, dilate);
        for (int strip : kStrips) {
          const Plane out = run_morphology(dilate, radius, in, strip);
          for (int y = 0; y < size.height; ++y)
            for (int x = 0; x < size.width; ++x)
              ASSERT_TRUE(test::same_bits(out.at(x, y), reference.at(x, y)))
                  << (dilate ? "dilate" : "erode") << " radius " << radius << ", " << size.width
                  << "x" << size.height << ", strips of " << strip << ", at (" << x << ", " << y
                  << "): " << out.at(x, y) << " vs " << reference.at(x, y);
        }
      }
    }
  }
}

// Dilate of one white pixel, and what it must contain whatever the disk's exact shape.
Plane dilated_dot(int r, int& centre) {
  const int n = 2 * r + 9;
  centre = n / 2;
  Plane in(n, n);
  in.at(centre, centre) = 1.0f;
  return run_morphology(true, r, in, 3);
}

// A single white pixel dilates to the structuring element, the disk dx^2 + dy^2 <= r^2 + r
// (nodes/morphology.cpp): it holds every pixel within Euclidean distance r, nothing outside
// the (2r+1)^2 square, is mirror-symmetric left-right and up-down, leaves out the square's
// corners for r >= 2, and has that disk's pixel counts.
TEST(KernelMorphology, DilateOfOnePixelIsTheElement) {
  const int expected_count[] = {1, 9, 21, 37, 69};
  for (int r = 0; r <= 4; ++r) {
    int c = 0;
    const Plane out = dilated_dot(r, c);
    const int n = out.width();
    int count = 0;
    for (int y = 0; y < n; ++y) {
      for (int x = 0; x < n; ++x) {
        const float v = out.at(x, y);
        ASSERT_TRUE(v == 0.0f || v == 1.0f) << v;
        const int dx = x - c, dy = y - c;
        count += v == 1.0f;
        if (dx * dx + dy * dy <= r * r) {
          EXPECT_EQ(v, 1.0f) << "r " << r << " (" << dx << ", " << dy << ")";
        }
        if (std::abs(dx) > r || std::abs(dy) > r) {
          EXPECT_EQ(v, 0.0f) << "r " << r;
        }
        EXPECT_EQ(v, out.at(c - dx, y)) << "r " << r << ": left-right";
        EXPECT_EQ(v, out.at(x, c - dy)) << "r " << r << ": up-down";
      }
    }
    if (r >= 2) {
      EXPECT_EQ(out.at(c + r, c + r), 0.0f) << "r " << r << ": a square, not a disk";
    }
    EXPECT_EQ(count, expected_count[r]) << "r " << r;
  }
}

// The disk is the same turned by 90 degrees, so lines thicken equally in every direction.
TEST(KernelMorphology, DilateOfOnePixelIsSymmetricUnderQuarterTurns) {
  for (int r = 1; r <= 4; ++r) {
    int c = 0;
    const Plane out = dilated_dot(r, c);
    for (int y = 0; y < out.height(); ++y)
      for (int x = 0; x < out.width(); ++x)
        EXPECT_EQ(out.at(x, y), out.at(c + (y - c), c + (x - c)))
            << "r " << r << ": (" << x - c << ", " << y - c << ") vs its transpose";
  }
}

// Closing (erode after dilate) is extensive and idempotent, opening is anti-extensive; the
// closing of one pixel is that pixel; erode is dilate of the negative, negated.
TEST(KernelMorphology, ErodeOfDilateProperties) {
  const Plane in = random_plane(61, 47, -1.0f, 1.0f, 29);
  for (int r = 1; r <= 4; ++r) {
    const Plane closed = run_morphology(false, r, run_morphology(true, r, in, 32), 32);
    const Plane opened = run_morphology(true, r, run_morphology(false, r, in, 32), 32);
    const Plane closed_twice = run_morphology(false, r, run_morphology(true, r, closed, 32), 32);
    Plane negative(in.width(), in.height());
    for (int y = 0; y < in.height(); ++y)
      for (int x = 0; x < in.width(); ++x) negative.at(x, y) = -in.at(x, y);
    const Plane eroded = run_morphology(false, r, in, 32);
    const Plane dilated_negative = run_morphology(true, r, negative, 32);
    int changed = 0;
    for (int y = 0; y < in.height(); ++y) {
      for (int x = 0; x < in.width(); ++x) {
        ASSERT_GE(closed.at(x, y), in.at(x, y)) << "r " << r;
        ASSERT_LE(opened.at(x, y), in.at(x, y)) << "r " << r;
        ASSERT_EQ(closed_twice.at(x, y), closed.at(x, y)) << "r " << r;
        ASSERT_EQ(eroded.at(x, y), -dilated_negative.at(x, y)) << "r " << r;
        changed += closed.at(x, y) != in.at(x, y);
      }
    }
    EXPECT_GT(changed, 0) << "closing of noise changed nothing (r " << r << ")";

    Plane dot(21, 21);
    dot.at(10, 10) = 1.0f;
    const Plane dot_closed = run_morphology(false, r, run_morphology(true, r, dot, 5), 5);
    for (int y = 0; y < 21; ++y)
      for (int x = 0; x < 21; ++x) ASSERT_EQ(dot_closed.at(x, y), dot.at(x, y)) << "r " << r;
  }
}

}  // namespace
}  // namespace inkpass
