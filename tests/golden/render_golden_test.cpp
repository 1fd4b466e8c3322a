// Renderer goldens: the sample scene at 160x120 with a fixed Embree ISA (sse4.2, so they
// hold on any x86-64 machine), seed and sample count.

#include <gtest/gtest.h>

#include "golden/golden.h"
#include "support/test_support.h"

namespace inkpass {
namespace {

const std::string kSample = std::string(INKPASS_SOURCE_DIR) + "/samples/scenes/still_life.gltf";

// design.md: idiff-style thresholds for colour, absolute scene units for data, exact IDs.
const std::vector<test::ChannelGroup> kAovGroups = {
    {{"R", "G", "B", "A", "albedo.R", "albedo.G", "albedo.B", "light.R", "light.G", "light.B",
      "hull.A"},
     {"--fail", "0.004", "--failpercent", "0.02", "--hardfail", "0.012", "--warn", "0.002"},
     "colour: design.md's fail/failpercent/hardfail"},
    {{"Z", "P.X", "P.Y", "P.Z", "UV.U", "UV.V"},
     {"--fail", "1e-4", "--hardfail", "1e-3", "--warn", "1e-5"},
     "data in scene units: float channels, only rounding may differ"},
    {{"N.X", "N.Y", "N.Z"},
     {"--fail", "0.002", "--warn", "0.001"},
     "normals: half channels (one ulp ~ 0.001)"},
    {{"UVd.dUdx", "UVd.dUdy", "UVd.dVdx", "UVd.dVdy"},
     {"--fail", "1e-5", "--failpercent", "0.1", "--hardfail", "1e-3", "--warn", "1e-6"},
     "UV derivatives are small numbers, and glibc's libm takes its FMA paths on CPUs that have "
     "FMA: on an AVX-512 Xeon 5 pixels (0.026%) differed by up to 2.2e-5 from the reference"},
    {{"CryptoObject00.R", "CryptoObject00.G", "CryptoObject00.B", "CryptoObject00.A"},
     {"--fail", "0", "--warn", "0"},
     "IDs exact"},
};

TEST(RenderGolden, StillLife) {
  test::ScratchDir dir;
  const std::string out = dir.file("still_life.exr");
  const auto r = test::run_inkpass({"render", kSample, "-o", out, "--size", "160x120", "--spp", "2",
                                    "--seed", "7", "--embree-isa", "sse4.2", "--threads", "2"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  test::check_golden(out, "render/still_life.exr", kAovGroups);
}

TEST(RenderGolden, StillLifeTurntableFrame) {
  test::ScratchDir dir;
  const auto r = test::run_inkpass({"render", kSample, "-o", dir.file("t.####.exr"), "--size",
                                    "96x96", "--frames", "1-4", "--turntable", "90", "--embree-isa",
                                    "sse4.2", "--aovs", "beauty,depth,normal,id"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  test::check_golden(dir.file("t.0004.exr"), "render/still_life_turntable_0004.exr",
                     {{{"R", "G", "B", "A"}, kAovGroups[0].thresholds, kAovGroups[0].why},
                      {{"Z"}, kAovGroups[1].thresholds, kAovGroups[1].why},
                      kAovGroups[2],
                      kAovGroups[4]});
}

}  // namespace
}  // namespace inkpass
