// Renderer goldens: the sample scene at 160x120 with a fixed Embree ISA (sse4.2, so they
// hold on any x86-64 machine), seed and sample count.

#include <gtest/gtest.h>

#include <map>
#include <set>

#include "core/aov.h"
#include "golden/golden.h"
#include "io/image_io.h"
#include "render/cryptomatte.h"
#include "render/renderer.h"
#include "support/test_support.h"

namespace inkpass {
namespace {

const std::string kSample = std::string(INKPASS_SOURCE_DIR) + "/samples/scenes/still_life.gltf";

// The thresholds of each way of comparing an AOV (core/aov.h's AovComparison; design.md:
// idiff-style thresholds for colour, absolute scene units for data, exact IDs).
test::ChannelGroup comparison_group(AovComparison comparison) {
  switch (comparison) {
    case AovComparison::colour:
      return {
          {},
          {"--fail", "0.004", "--failpercent", "0.02", "--hardfail", "0.012", "--warn", "0.002"},
          "colour: design.md's fail/failpercent/hardfail"};
    case AovComparison::scene_units:
      return {{},
              {"--fail", "1e-4", "--hardfail", "1e-3", "--warn", "1e-5"},
              "data in scene units: float channels, only rounding may differ"};
    case AovComparison::half_vector:
      return {
          {}, {"--fail", "0.002", "--warn", "0.001"}, "normals: half channels (one ulp ~ 0.001)"};
    case AovComparison::derivative:
      return {{},
              {"--fail", "1e-5", "--failpercent", "0.1", "--hardfail", "1e-3", "--warn", "1e-6"},
              "UV derivatives are small numbers, and glibc's libm takes its FMA paths on CPUs "
              "that have FMA: on an AVX-512 Xeon 5 pixels (0.026%) differed by up to 2.2e-5 from "
              "the reference"};
    case AovComparison::exact:
      return {{}, {"--fail", "0", "--warn", "0"}, "IDs exact"};
  }
  return {};
}

// One group per comparison, holding the channels of `aovs` that compare that way.
std::vector<test::ChannelGroup> aov_groups(const std::set<Aov>& aovs) {
  std::map<AovComparison, test::ChannelGroup> groups;
  for (const auto& c : render::aov_channels(aovs)) {
    const AovSpec* owner = nullptr;
    for (const AovSpec& spec : kAovTable)
      for (int k = 0; k < spec.channel_count; ++k)
        if (c.name == spec.channels[size_t(k)].file) owner = &spec;
    const AovComparison comparison = owner ? owner->comparison : aov_spec(Aov::id).comparison;
    if (!groups.count(comparison)) groups[comparison] = comparison_group(comparison);
    groups[comparison].channels.push_back(c.name);
  }
  std::vector<test::ChannelGroup> out;
  for (auto& [comparison, group] : groups) out.push_back(std::move(group));
  return out;
}

// Renders the sample to `out` with seed 7 and Embree's SSE4.2 path (the same bits on any
// x86-64 machine) and `options`; false (with a test failure) when the render fails.
bool render_sample(const std::string& out, std::vector<std::string> options) {
  std::vector<std::string> args = {"render", kSample, "-o",           out,
                                   "--seed", "7",     "--embree-isa", "sse4.2"};
  args.insert(args.end(), options.begin(), options.end());
  const auto r = test::run_inkpass(args);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return r.exit_code == 0;
}

TEST(RenderGolden, StillLife) {
  test::ScratchDir dir;
  const std::string out = dir.file("still_life.exr");
  ASSERT_TRUE(render_sample(out, {"--size", "160x120", "--spp", "2", "--threads", "2"}));
  test::check_golden(out, "render/still_life.exr", aov_groups(render::default_aovs()));
}

// Cryptomatte's deeper ranks: at 2 spp (the golden above) a pixel sees at most 2 objects, so
// CryptoObject01 and 02 (ranks 2-5) are zero there and a renderer writing only 2 ranks passed.
// Small pixels and 16 samples put 3 and 4 objects in the pixels where the objects meet: the
// test first checks that ranks 2 and 3 are populated, then compares exactly. (No pixel of the
// still life sees 5 objects, even at 8x6 and 64 spp, so ranks 4 and 5 stay zero here.)
TEST(RenderGolden, CryptomatteRanksBeyondTheSecond) {
  test::ScratchDir dir;
  const std::string out = dir.file("crypto.exr");
  ASSERT_TRUE(render_sample(out, {"--size", "32x24", "--spp", "16", "--aovs", "id"}));
  const Image image = io::read_image(out);
  for (const char* coverage : {"CryptoObject01.G", "CryptoObject01.A"}) {
    int populated = 0;
    const Plane& p = image.plane(coverage);
    for (int y = 0; y < p.height(); ++y)
      for (int x = 0; x < p.width(); ++x) populated += p.at(x, y) > 0;
    EXPECT_GT(populated, 0) << coverage << " (a rank's coverage) is zero everywhere";
  }
  test::check_golden(out, "render/still_life_cryptomatte_ranks.exr", aov_groups({Aov::id}));
}

// Rank 4: one pixel of the whole view at 256 spp sees all five objects of the still life, so
// ranks 0-4 hold exactly the manifest's five ids, their coverages sum to the pixel's, and
// rank 5 (a sixth object) is empty. The writer's layout of rank 5 is pinned in
// cryptomatte_test.cpp (WritePixelFillsEverySixthRank).
TEST(RenderGolden, CryptomatteFifthRankHoldsTheFifthObject) {
  test::ScratchDir dir;
  const std::string out = dir.file("one.exr");
  ASSERT_TRUE(render_sample(out, {"--size", "1x1", "--spp", "256", "--aovs", "beauty,id"}));
  const Image image = io::read_image(out);
  const std::string manifest =
      std::get<std::string>(image.metadata().at("cryptomatte/3ae39a5/manifest"));
  std::set<float> expected;
  for (const char* name : {"cube", "cylinder", "ground", "sphere", "torus"}) {
    ASSERT_NE(manifest.find(std::string("\"") + name + "\""), std::string::npos) << manifest;
    expected.insert(render::cryptomatte_id(name));
  }
  std::set<float> ids;
  double coverage = 0;
  for (int rank = 0; rank < 5; ++rank) {
    const std::string layer = "CryptoObject0" + std::to_string(rank / 2);
    const std::string id = layer + (rank % 2 ? ".B" : ".R"), cov = layer + (rank % 2 ? ".A" : ".G");
    EXPECT_GT(image.plane(cov).at(0, 0), 0.0f) << "rank " << rank;
    ids.insert(image.plane(id).at(0, 0));
    coverage += image.plane(cov).at(0, 0);
  }
  EXPECT_EQ(ids, expected);
  EXPECT_NEAR(coverage, image.plane("A").at(0, 0), 1e-5);
  EXPECT_EQ(image.plane("CryptoObject02.B").at(0, 0), 0.0f);
  EXPECT_EQ(image.plane("CryptoObject02.A").at(0, 0), 0.0f);
}

TEST(RenderGolden, StillLifeTurntableFrame) {
  test::ScratchDir dir;
  const auto r = test::run_inkpass({"render", kSample, "-o", dir.file("t.####.exr"), "--size",
                                    "96x96", "--frames", "1-4", "--turntable", "90", "--embree-isa",
                                    "sse4.2", "--aovs", "beauty,depth,normal,id"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  test::check_golden(dir.file("t.0004.exr"), "render/still_life_turntable_0004.exr",
                     aov_groups({Aov::beauty, Aov::depth, Aov::normal, Aov::id}));
}

}  // namespace
}  // namespace inkpass
