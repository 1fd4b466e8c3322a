#include "core/image.h"

#include <gtest/gtest.h>

#include <cstdint>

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
