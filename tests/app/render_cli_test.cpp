// inkpass render from the command line: the sample scene, frame sequences, and bad input
// (scene files, sizes, options) with their exit codes and messages.

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <filesystem>

#include "core/metadata.h"
#include "io/image_io.h"
#include "support/test_support.h"

namespace inkpass {
namespace {

const std::string kSample = std::string(INKPASS_SOURCE_DIR) + "/samples/scenes/still_life.gltf";

TEST(RenderCli, SampleSceneWritesEveryAov) {
  test::ScratchDir dir;
  const auto r =
      test::run_inkpass({"render", kSample, "-o", dir.file("still.exr"), "--size", "64x48"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("Saved: '" + dir.file("still.exr") + "'"), std::string::npos) << r.out;
  const io::ImageHeader h = io::read_header(dir.file("still.exr"));
  EXPECT_EQ(h.width, 64);
  EXPECT_EQ(h.height, 48);
  std::vector<std::string> names;
  for (const auto& c : h.channels) names.push_back(c.name);
  for (const char* want : {"R", "G", "B", "A", "albedo.R", "light.G", "Z", "N.X", "P.Z", "UV.U",
                           "UVd.dVdy", "hull.A", "CryptoObject00.R", "CryptoObject02.A"})
    EXPECT_NE(std::find(names.begin(), names.end(), want), names.end()) << want;
  for (const auto& c : h.channels) {
    const bool is_float = c.name == "Z" || c.name.rfind("P.", 0) == 0 ||
                          c.name.rfind("UV", 0) == 0 || c.name.rfind("Crypto", 0) == 0;
    EXPECT_EQ(c.type, is_float ? io::PixelType::float32 : io::PixelType::half) << c.name;
  }
  EXPECT_TRUE(h.metadata.count("worldToCamera"));
  EXPECT_TRUE(h.metadata.count("worldToNDC"));
  EXPECT_TRUE(h.metadata.count("cryptomatte/3ae39a5/manifest"));
}

// --layout multipart: one part per AOV layer (Nuke's and Arnold's layout), the same
// channels, pixels and metadata as the single-part file; zip or zips only.
TEST(RenderCli, MultipartLayoutHasOnePartPerLayerAndTheSamePixels) {
  test::ScratchDir dir;
  const std::string single = dir.file("single.exr"), multi = dir.file("multi.exr");
  ASSERT_EQ(test::run_inkpass({"render", kSample, "-o", single, "--size", "40x30"}).exit_code, 0);
  const auto r = test::run_inkpass(
      {"render", kSample, "-o", multi, "--size", "40x30", "--layout", "multipart"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const io::ImageHeader h = io::read_header(multi);
  auto sorted = [](std::vector<io::ChannelInfo> c) {  // in file order: by part, then by name
    std::sort(c.begin(), c.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
    return c;
  };
  EXPECT_EQ(sorted(h.channels), sorted(io::read_header(single).channels));
  EXPECT_EQ(std::get<int>(h.metadata.at("inkpass/parts")), 11);  // rgba + 10 layers
  EXPECT_TRUE(h.metadata.count("cryptomatte/3ae39a5/manifest"));
  const Image a = io::read_image(single), b = io::read_image(multi);
  for (const auto& c : a.channels())
    for (int y = 0; y < a.height(); ++y)
      ASSERT_EQ(std::memcmp(c.plane.row(y), b.plane(c.name).row(y), 40 * sizeof(float)), 0)
          << c.name;

  const auto piz = test::run_inkpass({"render", kSample, "-o", dir.file("piz.exr"), "--size",
                                      "40x30", "--layout", "multipart", "--compression", "piz"});
  EXPECT_EQ(piz.exit_code, 2);
  EXPECT_NE(piz.err.find("exr-multipart-compression"), std::string::npos) << piz.err;
  EXPECT_FALSE(std::filesystem::exists(dir.file("piz.exr")));
}

// The header's camera follows OpenEXR's standard attributes, as Nuke's camera-from-metadata
// recipes read them: every covered pixel's world position P, taken through worldToNDC (row
// vectors), lands within half a pixel of the pixel's centre with (0, 0) at the top-left and
// (1, 1) at the bottom-right, and its z through worldToCamera (left-handed, +Z forward) is
// the Z AOV. Before, both were glTF's (-Z forward, NDC [-1, 1] with +Y up): a camera built
// from them looked backwards.
TEST(RenderCli, CameraMatricesAreOpenExrsStandardAttributes) {
  test::ScratchDir dir;
  const int w = 40, h = 30;
  const auto r = test::run_inkpass({"render", kSample, "-o", dir.file("cam.exr"), "--size", "40x30",
                                    "--spp", "1", "--aovs", "beauty,depth,position"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Image image = io::read_image(dir.file("cam.exr"));
  const auto ndc = std::get<Matrix44>(image.metadata().at("worldToNDC"));
  const auto cam = std::get<Matrix44>(image.metadata().at("worldToCamera"));
  auto times = [](const std::array<float, 4>& p, const Matrix44& m) {
    std::array<double, 4> out{};
    for (int j = 0; j < 4; ++j)
      for (int i = 0; i < 4; ++i) out[size_t(j)] += double(p[size_t(i)]) * m[size_t(i * 4 + j)];
    return out;
  };
  int covered = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      if (image.plane("A").at(x, y) < 1.0f) continue;  // no hit, or a silhouette's mix
      ++covered;
      const std::array<float, 4> p{image.plane("P.X").at(x, y), image.plane("P.Y").at(x, y),
                                   image.plane("P.Z").at(x, y), 1.0f};
      const auto q = times(p, ndc);
      EXPECT_NEAR(q[0] / q[3] * w, x + 0.5, 0.5 + 1e-3) << "pixel " << x << "," << y;
      EXPECT_NEAR(q[1] / q[3] * h, y + 0.5, 0.5 + 1e-3) << "pixel " << x << "," << y;
      const auto c = times(p, cam);
      const float z = image.plane("Z").at(x, y);
      EXPECT_NEAR(c[2], z, 1e-4 * z) << "pixel " << x << "," << y;
    }
  EXPECT_GT(covered, w * h / 4);
}

TEST(RenderCli, FrameSequenceFollowsThePattern) {
  test::ScratchDir dir;
  const auto r = test::run_inkpass({"render", kSample, "-o", dir.file("shot.####.exr"), "--size",
                                    "16x16", "--frames", "1-5x2", "--aovs", "beauty,depth"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(dir.entries(),
            (std::vector<std::string>{"shot.0001.exr", "shot.0003.exr", "shot.0005.exr"}));
  EXPECT_NE(r.out.find("Progress: 3/3 frames (100%)"), std::string::npos) << r.out;
  const auto h = io::read_header(dir.file("shot.0003.exr"));
  EXPECT_EQ(h.channels.size(), 5u);  // R G B A Z
}

TEST(RenderCli, AnimationMovesTheTorus) {
  test::ScratchDir dir;
  const auto r = test::run_inkpass({"render", kSample, "-o", dir.file("a.####.exr"), "--size",
                                    "48x48", "--frames", "1,13", "--aovs", "depth"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto diff = test::run_inkpass({"diff", dir.file("a.0001.exr"), dir.file("a.0013.exr")});
  EXPECT_EQ(diff.exit_code, 2) << "half a turn later the depth differs: " << diff.out;
}

TEST(RenderCli, TurntableOrbitsTheCamera) {
  test::ScratchDir dir;
  const auto r = test::run_inkpass({"render", kSample, "-o", dir.file("t.#.exr"), "--size", "24x24",
                                    "--frames", "1-4", "--turntable", "360", "--aovs", "beauty"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(test::run_inkpass({"diff", dir.file("t.0001.exr"), dir.file("t.0002.exr")}).exit_code,
            2);
}

TEST(RenderCli, OutputIsIdenticalForAnyThreadCount) {
  test::ScratchDir dir;
  for (const char* threads : {"1", "2"}) {
    const auto r =
        test::run_inkpass({"render", kSample, "-o", dir.file(std::string("t") + threads + ".exr"),
                           "--size", "40x30", "--spp", "4", "--threads", threads});
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  const auto d = test::run_inkpass(
      {"diff", dir.file("t1.exr"), dir.file("t2.exr"), "--fail", "0", "--warn", "0"});
  EXPECT_EQ(d.exit_code, 0) << d.out;
}

TEST(RenderCli, OtherAssimpFormatsOnlyWhenAsked) {
  const std::string duck = "/usr/share/assimp/models/Collada/duck.dae";
  if (!std::filesystem::exists(duck)) INKPASS_SKIP_OPTIONAL("assimp-testmodels is not installed");
  test::ScratchDir dir;
  auto r = test::run_inkpass({"render", duck, "-o", dir.file("duck.exr"), "--size", "16x16"});
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_NE(r.err.find("--any-scene-format"), std::string::npos) << r.err;
  r = test::run_inkpass(
      {"render", duck, "-o", dir.file("duck.exr"), "--size", "16x16", "--any-scene-format"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(std::filesystem::exists(dir.file("duck.exr")));
}

struct BadRender {
  std::vector<std::string> args;
  int exit_code;
  std::string message;
};

class RenderCliBadInput : public ::testing::TestWithParam<BadRender> {};

TEST_P(RenderCliBadInput, FailsCleanlyWithAMessage) {
  test::ScratchDir dir;
  std::vector<std::string> args = {"render"};
  for (const auto& a : GetParam().args) args.push_back(a == "OUT" ? dir.file("o.####.exr") : a);
  const auto r = test::run_inkpass(args);
  EXPECT_EQ(r.exit_code, GetParam().exit_code) << r.err;
  EXPECT_NE(r.err.find(GetParam().message), std::string::npos) << r.err;
  EXPECT_TRUE(dir.entries().empty()) << "no partial output";
}

INSTANTIATE_TEST_SUITE_P(
    Cases, RenderCliBadInput,
    ::testing::Values(
        BadRender{{kSample, "-o", "OUT", "--size", "100000x100000"}, 2, "out of range"},
        BadRender{{kSample, "-o", "OUT", "--size", "0x10"}, 2, "out of range"},
        BadRender{{kSample, "-o", "OUT", "--size", "big"}, 2, "bad --size 'big'"},
        BadRender{{kSample, "-o", "OUT", "--spp", "0"}, 2, "--spp"},
        BadRender{{kSample, "-o", "OUT", "--frames", "1-"}, 2, "bad frame spec"},
        BadRender{{kSample, "-o", "OUT", "--aovs", "beuaty"}, 2, "unknown AOV 'beuaty'"},
        BadRender{{kSample, "-o", "single.exr", "--frames", "1-2"}, 2, "frame token"},
        BadRender{{kSample, "-o", "beauty.png"}, 2, "is not an .exr file"},
        BadRender{{"/no/such/scene.gltf", "-o", "OUT"}, 3, "/no/such/scene.gltf"},
        BadRender{{"/usr/share/assimp/models/invalid/empty.obj", "-o", "OUT"}, 3, "empty.obj"}));

}  // namespace
}  // namespace inkpass
