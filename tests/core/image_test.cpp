#include "core/image.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <vector>

#include "core/diagnostics.h"

namespace inkpass {
namespace {

TEST(Plane, RowsAreAlignedPaddedAndZeroed) {
  for (int w : {1, 15, 16, 17, 1920}) {
    Plane p(w, 3);
    EXPECT_EQ(p.stride() % kRowAlignFloats, 0) << w;
    EXPECT_GE(p.stride(), w);
    for (int y = 0; y < 3; ++y) {
      EXPECT_EQ(reinterpret_cast<uintptr_t>(p.row(y)) % 64, 0u) << w << " row " << y;
      for (int x = 0; x < w; ++x) EXPECT_EQ(p.at(x, y), 0.0f);
    }
  }
}

TEST(Plane, CopyIsDeep) {
  Plane a(5, 5);
  a.at(2, 2) = 3.0f;
  Plane b = a;
  b.at(2, 2) = 4.0f;
  EXPECT_EQ(a.at(2, 2), 3.0f);
  EXPECT_EQ(b.at(2, 2), 4.0f);
}

TEST(Plane, NegativeSizeThrows) {
  EXPECT_THROW(Plane(-1, 4), std::length_error);
}

// Restores the default recycling limit, emptying the pool first so tests start alike.
struct RecyclingLimit {
  explicit RecyclingLimit(size_t bytes) {
    set_plane_recycling_limit(0);
    set_plane_recycling_limit(bytes);
  }
  ~RecyclingLimit() {
    set_plane_recycling_limit(0);
    set_plane_recycling_limit(kDefaultPlaneRecyclingBytes);
  }
};

constexpr int kBigWidth = 600, kBigHeight = 500;  // 1.2 MB: mmap'd in one 2 MiB block
constexpr size_t kBigBlock = size_t(2) << 20;

TEST(PlaneRecycling, AFreedBlockServesTheNextPlaneOfItsSizeZeroed) {
  RecyclingLimit limit(size_t(64) << 20);
  const float* first = nullptr;
  {
    Plane a = Plane::uninitialized(kBigWidth, kBigHeight);
    a.fill(7.0f);
    first = a.data();
  }
  EXPECT_EQ(recycled_plane_bytes(), kBigBlock);
  Plane b(kBigWidth, kBigHeight);
  EXPECT_EQ(b.data(), first);  // the same block, taken from the pool
  EXPECT_EQ(recycled_plane_bytes(), 0u);
  for (int y = 0; y < kBigHeight; ++y)
    for (int x = 0; x < kBigWidth; ++x) ASSERT_EQ(b.at(x, y), 0.0f) << x << "," << y;
}

TEST(PlaneRecycling, UninitializedPlanesKeepTheirRowPaddingZero) {
  RecyclingLimit limit(size_t(64) << 20);
  {
    Plane poisoned = Plane::uninitialized(kBigWidth, kBigHeight);
    std::fill_n(poisoned.data(), size_t(poisoned.stride()) * kBigHeight, -1.0f);
  }
  Plane p = Plane::uninitialized(kBigWidth, kBigHeight);
  ASSERT_GT(p.stride(), kBigWidth);
  EXPECT_EQ(p.at(0, 0), -1.0f);  // the recycled block's old pixels: not cleared
  for (int y = 0; y < kBigHeight; ++y)
    for (std::ptrdiff_t x = kBigWidth; x < p.stride(); ++x) ASSERT_EQ(p.row(y)[x], 0.0f) << y;
}

TEST(PlaneRecycling, TheLimitBoundsWhatIsKeptOldestOut) {
  RecyclingLimit limit(3 * kBigBlock);
  std::vector<Plane> planes;
  for (int i = 0; i < 5; ++i) planes.push_back(Plane::uninitialized(kBigWidth, kBigHeight));
  const float* newest = planes.back().data();
  for (Plane& p : planes) p = Plane();  // frees in order: the last three evict the first two
  EXPECT_EQ(recycled_plane_bytes(), 3 * kBigBlock);
  Plane again(kBigWidth, kBigHeight);
  EXPECT_EQ(again.data(), newest);  // the most recently freed block is taken first
  set_plane_recycling_limit(0);
  EXPECT_EQ(recycled_plane_bytes(), 0u);
  { Plane freed_without_pool(kBigWidth, kBigHeight); }
  EXPECT_EQ(recycled_plane_bytes(), 0u);
}

TEST(PlaneRecycling, SmallPlanesAreNotKept) {
  RecyclingLimit limit(size_t(64) << 20);
  { Plane small(100, 100); }
  EXPECT_EQ(recycled_plane_bytes(), 0u);
}

TEST(Image, ChannelsAndLayers) {
  Image image(4, 4);
  for (const char* n : {"R", "G", "B", "A", "N.X", "N.Y", "N.Z", "light.R", "Z"})
    image.add_channel(n);
  EXPECT_EQ(image.layers(), (std::vector<std::string>{"", "N", "light"}));
  EXPECT_EQ(image.channels_in_layer(""), (std::vector<std::string>{"R", "G", "B", "A", "Z"}));
  EXPECT_EQ(image.channels_in_layer("N"), (std::vector<std::string>{"N.X", "N.Y", "N.Z"}));
  EXPECT_THROW(image.add_channel("N.X"), std::invalid_argument);
  EXPECT_THROW(image.plane("N.W"), std::out_of_range);
  EXPECT_EQ(layer_of("CryptoObject00.R"), "CryptoObject00");
  EXPECT_EQ(base_of("ViewLayer.Depth.Z"), "Z");
  EXPECT_EQ(layer_of("ViewLayer.Depth.Z"), "ViewLayer.Depth");
}

TEST(Region, IntersectAndCount) {
  const Region a{0, 0, 10, 10}, b{5, 5, 20, 8};
  EXPECT_EQ(a.intersect(b), (Region{5, 5, 10, 8}));
  EXPECT_TRUE(a.intersect(Region{20, 20, 30, 30}).empty());
  EXPECT_EQ(a.pixel_count(), 100);
}

TEST(Diagnostic, CompilerStyleFormat) {
  Diagnostic d{Severity::error,
               "param-unknown",
               "node 'ink' (Outline) has no parameter 'widht'",
               {"toon.jsonc", 12, 7},
               "did you mean 'width'?"};
  EXPECT_EQ(d.format(),
            "toon.jsonc:12:7: error[param-unknown]: node 'ink' (Outline) has no parameter "
            "'widht'\n  hint: did you mean 'width'?");
  Diagnostic w{Severity::warning, "texture-missing", "using the base colour", {"a.gltf"}, {}};
  EXPECT_EQ(w.format(), "a.gltf: warning[texture-missing]: using the base colour");
}

}  // namespace
}  // namespace inkpass
