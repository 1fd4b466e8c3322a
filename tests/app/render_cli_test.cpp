// inkpass render from the command line: the sample scene, frame sequences, and bad input
// (scene files, sizes, options) with their exit codes and messages.

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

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
                           "UVd.W", "UV.A", "hull.A", "CryptoObject00.R", "CryptoObject02.A"})
    EXPECT_NE(std::find(names.begin(), names.end(), want), names.end()) << want;
  for (const auto& c : h.channels) {
    const bool is_float = c.name == "Z" || c.name.rfind("P.", 0) == 0 ||
                          c.name.rfind("UV", 0) == 0 || c.name.rfind("Crypto", 0) == 0;
    EXPECT_EQ(c.type, is_float ? io::PixelType::float32 : io::PixelType::half) << c.name;
  }
  EXPECT_TRUE(h.metadata.count("worldToCamera"));
  EXPECT_TRUE(h.metadata.count("worldToNDC"));
  EXPECT_TRUE(h.metadata.count("cryptomatte/3ae39a5/manifest"));

  // The pixels hold what each AOV means, not only the channel names: alpha in [0, 1]; where
  // a surface is hit, a positive depth, a unit normal, an albedo in [0, 1], non-negative
  // light and a first Cryptomatte rank with coverage; the inverted hull marks some pixels.
  const Image image = io::read_image(dir.file("still.exr"));
  int hit = 0, hull = 0;
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 64; ++x) {
      const float a = image.plane("A").at(x, y);
      ASSERT_TRUE(a >= 0 && a <= 1) << x << "," << y;
      hull += image.plane("hull.A").at(x, y) > 0.5f;
      if (a < 1) continue;
      ++hit;
      const float z = image.plane("Z").at(x, y);
      EXPECT_TRUE(std::isfinite(z) && z > 0) << x << "," << y;
      const float nx = image.plane("N.X").at(x, y), ny = image.plane("N.Y").at(x, y),
                  nz = image.plane("N.Z").at(x, y);
      EXPECT_NEAR(std::sqrt(nx * nx + ny * ny + nz * nz), 1.0f, 0.01f) << x << "," << y;
      for (const char* c : {"albedo.R", "albedo.G", "albedo.B"})
        EXPECT_TRUE(image.plane(c).at(x, y) >= 0 && image.plane(c).at(x, y) <= 1) << c;
      for (const char* c : {"light.R", "light.G", "light.B"}) EXPECT_GE(image.plane(c).at(x, y), 0);
      EXPECT_GT(image.plane("CryptoObject00.G").at(x, y), 0.0f) << x << "," << y;
    }
  EXPECT_GT(hit, 64 * 48 / 2);  // the ground fills the view
  EXPECT_GT(hull, 0);
}

// --layout multipart, the default for zip and zips: one part per AOV layer (Nuke's and
// Arnold's layout), the same channels, pixels and metadata as the single-part file; zip or
// zips only, so another compression writes one part unless multipart is asked for.
TEST(RenderCli, MultipartLayoutHasOnePartPerLayerAndTheSamePixels) {
  test::ScratchDir dir;
  const std::string single = dir.file("single.exr"), multi = dir.file("multi.exr");
  ASSERT_EQ(
      test::run_inkpass({"render", kSample, "-o", single, "--size", "40x30", "--layout", "single"})
          .exit_code,
      0);
  const auto r = test::run_inkpass({"render", kSample, "-o", multi, "--size", "40x30"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_FALSE(io::read_header(single).metadata.count("inkpass/parts"));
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
  const auto piz_default = test::run_inkpass(
      {"render", kSample, "-o", dir.file("piz.exr"), "--size", "40x30", "--compression", "piz"});
  ASSERT_EQ(piz_default.exit_code, 0) << piz_default.err;
  EXPECT_FALSE(io::read_header(dir.file("piz.exr")).metadata.count("inkpass/parts"));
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
  EXPECT_NE(r.out.find("Progress: 100% (3/3 frames)\nALF_PROGRESS 100%\nopenjd_progress: 100\n"),
            std::string::npos)
      << r.out;
  const auto h = io::read_header(dir.file("shot.0003.exr"));
  EXPECT_EQ(h.channels.size(), 5u);  // R G B A Z
  // A frame's time is its number's, not its place in the list: frame 3 rendered alone (as a
  // farm task renders its chunk) is frame 3 of the sequence, bit for bit.
  const auto alone = test::run_inkpass({"render", kSample, "-o", dir.file("alone.exr"), "--size",
                                        "16x16", "--frames", "3", "--aovs", "beauty,depth"});
  ASSERT_EQ(alone.exit_code, 0) << alone.err;
  const auto same = test::run_inkpass(
      {"diff", dir.file("alone.exr"), dir.file("shot.0003.exr"), "--fail", "0", "--warn", "0"});
  EXPECT_EQ(same.exit_code, 0) << same.out;
  const auto moved = test::run_inkpass({"diff", dir.file("alone.exr"), dir.file("shot.0001.exr")});
  EXPECT_EQ(moved.exit_code, 2) << "the torus turns between frames 1 and 3: " << moved.out;
}

// Missing output folders are made, as the Write node (and Nuke's and Blender's writers)
// make them; a folder that cannot be made is named, with nothing written.
TEST(RenderCli, MissingOutputFoldersAreMade) {
  test::ScratchDir dir;
  auto r = test::run_inkpass({"render", kSample, "-o", dir.file("renders/a/shot.####.exr"),
                              "--size", "8x8", "--aovs", "beauty"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(std::filesystem::is_regular_file(dir.file("renders/a/shot.0001.exr")));
  test::write_bytes(dir.file("plain"), "a file, not a folder");
  r = test::run_inkpass(
      {"render", kSample, "-o", dir.file("plain/b/shot.exr"), "--size", "8x8", "--aovs", "beauty"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("error[write-failed]: cannot create folder '" + dir.file("plain/b") + "'"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(r.out.find("Saved"), std::string::npos) << r.out;
}

// --skip-existing (a requeued farm task): frames whose file exists are kept as they are, the
// missing one is rendered, and the temporary a killed run left is removed.
TEST(RenderCli, SkipExistingRendersOnlyTheMissingFrames) {
  test::ScratchDir dir;
  const std::vector<std::string> args = {"render", kSample, "-o",       dir.file("s.#.exr"),
                                         "--size", "16x16", "--frames", "1-3",
                                         "--aovs", "beauty"};
  ASSERT_EQ(test::run_inkpass(args).exit_code, 0);
  const std::string second = test::read_bytes(dir.file("s.0002.exr"));
  std::filesystem::remove(dir.file("s.0002.exr"));
  std::ofstream(dir.file("s.0001.exr")) << "kept, not rendered again";
  // A killed run's temporary, from another host two hours ago: stale (atomic_file.h).
  const std::string temporary = dir.file(".s.0002.exr.inkpass-otherhost-4242-1.tmp.exr");
  std::ofstream(temporary) << "a killed run's temporary";
  std::filesystem::last_write_time(
      temporary, std::filesystem::file_time_type::clock::now() - std::chrono::hours(2));
  std::vector<std::string> again = args;
  again.push_back("--skip-existing");
  const auto r = test::run_inkpass(again);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(
      r.err.find("info[skip-existing]: frame 1: '" + dir.file("s.0001.exr") + "' exists, skipped"),
      std::string::npos)
      << r.err;
  EXPECT_EQ(test::read_bytes(dir.file("s.0001.exr")), "kept, not rendered again");
  EXPECT_EQ(test::read_bytes(dir.file("s.0002.exr")), second);
  EXPECT_NE(r.out.find("Progress: 100% (3/3 frames)\nALF_PROGRESS 100%\nopenjd_progress: 100\n"),
            std::string::npos)
      << r.out;
  EXPECT_EQ(dir.entries(), (std::vector<std::string>{"s.0001.exr", "s.0002.exr", "s.0003.exr"}));
}

TEST(RenderCli, AnimationMovesTheTorus) {
  test::ScratchDir dir;
  const auto r = test::run_inkpass({"render", kSample, "-o", dir.file("a.####.exr"), "--size",
                                    "48x48", "--frames", "1,13", "--aovs", "depth"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // Half a turn later the torus's depth differs, and only the torus's: the static objects
  // and the ground keep theirs exactly. Before, the test only asked that the frames differ.
  const Image a = io::read_image(dir.file("a.0001.exr")),
              b = io::read_image(dir.file("a.0013.exr"));
  int moved = 0;
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 48; ++x) moved += a.plane("Z").at(x, y) != b.plane("Z").at(x, y);
  EXPECT_GT(moved, 20);
  EXPECT_LT(moved, 48 * 48 / 4) << "most of the frame is static";
}

// --turntable 360 over 4 frames: the camera (from each frame's worldToCamera, a rigid
// transform) steps 90 degrees around a vertical axis, at one height and one distance from
// it, and turns with it. Before, the test only asked that two frames differ.
TEST(RenderCli, TurntableOrbitsTheCamera) {
  test::ScratchDir dir;
  const auto r = test::run_inkpass({"render", kSample, "-o", dir.file("t.#.exr"), "--size", "24x24",
                                    "--frames", "1-4", "--turntable", "360", "--aovs", "beauty"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::vector<std::array<double, 3>> position, forward;
  for (int f = 1; f <= 4; ++f) {
    const auto header = io::read_header(dir.file("t.000" + std::to_string(f) + ".exr"));
    const auto m = std::get<Matrix44>(header.metadata.at("worldToCamera"));
    // Row vectors: p_camera = p_world * M, M = [R 0; t 1]. The rows of R are orthonormal.
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        double dot = 0;
        for (int k = 0; k < 3; ++k) dot += double(m[size_t(i * 4 + k)]) * m[size_t(j * 4 + k)];
        ASSERT_NEAR(dot, i == j ? 1.0 : 0.0, 1e-5) << "frame " << f;
      }
    std::array<double, 3> c{}, z{};
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) c[size_t(i)] -= double(m[size_t(12 + j)]) * m[size_t(i * 4 + j)];
      z[size_t(i)] = m[size_t(i * 4 + 2)];  // the camera's +Z (forward) in world space
    }
    position.push_back(c);
    forward.push_back(z);
  }
  std::array<double, 3> centre{};
  for (const auto& p : position)
    for (int i = 0; i < 3; ++i) centre[size_t(i)] += p[size_t(i)] / 4;
  const double radius = std::hypot(position[0][0] - centre[0], position[0][2] - centre[2]);
  ASSERT_GT(radius, 0.1);
  std::vector<double> cosines;
  for (int f = 0; f < 4; ++f) {
    const auto& p = position[size_t(f)];
    const auto& q = position[size_t((f + 1) % 4)];
    EXPECT_NEAR(p[1], position[0][1], 1e-3 * radius) << "frame " << f + 1 << ": one height";
    EXPECT_NEAR(std::hypot(p[0] - centre[0], p[2] - centre[2]), radius, 1e-3 * radius);
    const double dot =
        (p[0] - centre[0]) * (q[0] - centre[0]) + (p[2] - centre[2]) * (q[2] - centre[2]);
    EXPECT_NEAR(dot, 0.0, 1e-3 * radius * radius)
        << "frames " << f + 1 << ", " << f + 2 << ": 90 degrees apart";
    // A positive angle turns right-handed about +Y: anticlockwise seen from above, so the
    // cross product of one step's positions about the axis points up (+Y). Turning the other
    // way passed every test but the golden suite (mutate.sh's m07).
    const double up =
        (p[2] - centre[2]) * (q[0] - centre[0]) - (p[0] - centre[0]) * (q[2] - centre[2]);
    EXPECT_NEAR(up, radius * radius, 1e-3 * radius * radius)
        << "frames " << f + 1 << ", " << f + 2 << ": a quarter turn anticlockwise from above";
    // The view turns with the camera: seen from above, the forward direction makes the same
    // angle with the way to the axis in every frame (the whole rig rotates), and looks at
    // the axis within a few degrees (the orbit turns about the scene's centre; the camera
    // frames the scene's bounds).
    const double to_x = centre[0] - p[0], to_z = centre[2] - p[2];
    const auto& z = forward[size_t(f)];
    const double cosine =
        (z[0] * to_x + z[2] * to_z) / (std::hypot(z[0], z[2]) * std::hypot(to_x, to_z));
    cosines.push_back(cosine);
    EXPECT_GT(cosine, std::cos(5 * 3.14159265358979 / 180)) << "frame " << f + 1;
    EXPECT_NEAR(cosine, cosines.front(), 1e-5) << "frame " << f + 1;
  }
}

// The orbit's angle comes from the frame's number over the shot: a farm chunk that renders
// frames 3-4 of a 1-4 turntable (--turntable-frames 1-4) writes the same frames, bit for bit;
// without --turntable-frames, 3-4 is a shot of its own, and frame 4 starts half a turn later.
TEST(RenderCli, TurntableChunksRenderTheFramesOfTheWholeShot) {
  test::ScratchDir dir;
  const std::vector<std::string> common = {"render", kSample,  "--size",      "16x16",
                                           "--aovs", "beauty", "--turntable", "360"};
  auto render = [&](const std::string& output, std::vector<std::string> extra) {
    std::vector<std::string> args = common;
    args.insert(args.end(), {"-o", dir.file(output)});
    args.insert(args.end(), extra.begin(), extra.end());
    const auto r = test::run_inkpass(args);
    EXPECT_EQ(r.exit_code, 0) << r.err;
  };
  render("shot.#.exr", {"--frames", "1-4"});
  render("chunk.#.exr", {"--frames", "3-4", "--turntable-frames", "1-4"});
  render("alone.#.exr", {"--frames", "3-4"});
  auto same = [&](const std::string& a, const std::string& b) {
    return test::run_inkpass({"diff", dir.file(a), dir.file(b), "--fail", "0", "--warn", "0"})
               .exit_code == 0;
  };
  EXPECT_TRUE(same("chunk.0003.exr", "shot.0003.exr"));
  EXPECT_TRUE(same("chunk.0004.exr", "shot.0004.exr"));
  // A shot of its own: frame 3 at 0 degrees, not the 180 of the whole shot's frame 3.
  EXPECT_FALSE(same("alone.0003.exr", "shot.0003.exr"));
  EXPECT_FALSE(same("alone.0004.exr", "shot.0004.exr"));

  const auto lone = test::run_inkpass(
      {"render", kSample, "-o", dir.file("x.exr"), "--size", "16x16", "--turntable-frames", "1-4"});
  EXPECT_EQ(lone.exit_code, 2);
  EXPECT_NE(lone.err.find("--turntable-frames requires --turntable"), std::string::npos)
      << lone.err;
  EXPECT_FALSE(std::filesystem::exists(dir.file("x.exr")));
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
