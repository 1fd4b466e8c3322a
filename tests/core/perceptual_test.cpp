#include "core/perceptual.h"

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <random>

namespace inkpass {
namespace {

constexpr int kSize = 48;

struct Rgb {
  float r, g, b;
};

// Three planes filled by `colour(x, y)`.
struct RgbImage {
  std::array<Plane, 3> planes{Plane(kSize, kSize), Plane(kSize, kSize), Plane(kSize, kSize)};
  template <class F>
  explicit RgbImage(F colour) {
    for (int y = 0; y < kSize; ++y)
      for (int x = 0; x < kSize; ++x) {
        const Rgb c = colour(x, y);
        planes[0].at(x, y) = c.r;
        planes[1].at(x, y) = c.g;
        planes[2].at(x, y) = c.b;
      }
  }
};

int64_t seen(const RgbImage& a, const RgbImage& b) {
  PerceptualInput input;
  input.width = input.height = kSize;
  for (int c = 0; c < 3; ++c) {
    input.a[c] = &a.planes[size_t(c)];
    input.b[c] = &b.planes[size_t(c)];
  }
  return perceptual_failures(input);
}

RgbImage grey(float v) {
  return RgbImage([v](int, int) { return Rgb{v, v, v}; });
}

// A 4-pixel checker of two greys, each times `scale`.
RgbImage checker(float scale) {
  return RgbImage([scale](int x, int y) {
    const float v = ((x / 4 + y / 4) % 2 ? 0.8f : 0.2f) * scale;
    return Rgb{v, v, v};
  });
}

constexpr int64_t kAll = int64_t(kSize) * kSize;

TEST(Perceptual, IdenticalImagesShowNoDifference) {
  EXPECT_EQ(seen(grey(0.5f), grey(0.5f)), 0);
  EXPECT_EQ(seen(checker(1), checker(1)), 0);
}

// At 100 cd/m² for white, a mid grey adapts the eye to about 50 cd/m², where Ward Larson's
// threshold is about 3.3 cd/m²: a 20% step (10 cd/m²) is seen everywhere, a 2% one nowhere.
TEST(Perceptual, ALuminanceStepIsSeenOnlyOverTheThresholdOfVisibility) {
  EXPECT_EQ(seen(grey(0.5f), grey(0.6f)), kAll);
  EXPECT_EQ(seen(grey(0.5f), grey(0.51f)), 0);
}

// Visual masking: the same 10% brightening that flat grey shows is hidden by a busy texture.
TEST(Perceptual, TextureMasksAStepThatFlatGreyShows) {
  EXPECT_EQ(seen(grey(0.5f), grey(0.55f)), kAll);
  EXPECT_EQ(seen(checker(1.0f), checker(1.1f)), 0);
  // A step that large is seen even there, though not everywhere.
  const int64_t large = seen(checker(1.0f), checker(1.5f));
  EXPECT_GT(large, 0);
  EXPECT_LT(large, kAll);
}

// The same luminance (Rec.709 weights) in another hue: only the CIELAB test sees it.
TEST(Perceptual, AHueChangeAtTheSameLuminanceIsSeen) {
  const float g = 0.3f + 0.2126f * 0.2f / 0.7152f;
  EXPECT_EQ(seen(RgbImage([](int, int) {
                   return Rgb{0.5f, 0.3f, 0.2f};
                 }),
                 RgbImage([g](int, int) {
                   return Rgb{0.3f, g, 0.2f};
                 })),
            kAll);
}

// Below 10 cd/m² colour vision fades (scotopic vision), and the colour test with it.
TEST(Perceptual, ColourIsNotJudgedInTheDark) {
  const float g = 0.3f + 0.2126f * 0.2f / 0.7152f, dark = 0.001f;
  EXPECT_EQ(seen(RgbImage([&](int, int) {
                   return Rgb{0.5f * dark, 0.3f * dark, 0.2f * dark};
                 }),
                 RgbImage([&](int, int) {
                   return Rgb{0.3f * dark, g * dark, 0.2f * dark};
                 })),
            0);
}

TEST(Perceptual, AMissingPlaneReadsAsZero) {
  const RgbImage colour([](int, int) { return Rgb{0.5f, 0.0f, 0.0f}; });
  PerceptualInput input;
  input.width = input.height = kSize;
  input.a[0] = &colour.planes[0];
  input.b[0] = &colour.planes[0];
  input.b[1] = &colour.planes[1];  // zeros: the same as no plane
  EXPECT_EQ(perceptual_failures(input), 0);
}

// idiff 2.4.7's -p reads its luminance from a channel that is not there (0), so only colour
// differences fail, at 0.01 (Δa*² + Δb*²) > 1 (docs/idiff-2.4.7.md).
TEST(PerceptualLikeIdiff, SeesOnlyColourAsIdiff247Does) {
  auto image = [](Rgb c, int width = 8, int height = 8) {
    Image i(width, height);
    i.add_channel("R").fill(c.r);
    i.add_channel("G").fill(c.g);
    i.add_channel("B").fill(c.b);
    return i;
  };
  const Image dark = image({0.1f, 0.1f, 0.1f}), light = image({0.9f, 0.9f, 0.9f});
  EXPECT_EQ(perceptual_failures_like_idiff({&dark, 0, 0}, {&light, 0, 0}), 0);
  const Image red = image({0.8f, 0.3f, 0.3f}), green = image({0.3f, 0.8f, 0.3f});
  EXPECT_EQ(perceptual_failures_like_idiff({&red, 0, 0}, {&green, 0, 0}), 64);
  // A small hue shift stays under the threshold.
  const Image red2 = image({0.8f, 0.31f, 0.3f});
  EXPECT_EQ(perceptual_failures_like_idiff({&red, 0, 0}, {&red2, 0, 0}), 0);
  // The union of the windows: red's 8x8 against a 4x8 green at x = 4 covers 8x8 where the
  // right half is red against green and the left half red against nothing (black).
  const Image half = image({0.3f, 0.8f, 0.3f}, 4, 8);
  EXPECT_EQ(perceptual_failures_like_idiff({&red, 0, 0}, {&half, 4, 0}), 64);
  // Fewer than three channels: the missing ones read 0, so grey is red.
  Image one(8, 8);
  one.add_channel("Y").fill(0.5f);
  const Image grey = image({0.5f, 0.5f, 0.5f});
  EXPECT_EQ(perceptual_failures_like_idiff({&one, 0, 0}, {&grey, 0, 0}), 64);
}

}  // namespace
}  // namespace inkpass
