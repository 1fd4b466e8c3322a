// The command line contract: --help and --version everywhere, exit 2 for usage errors.

#include <gtest/gtest.h>
#include <stdlib.h>

#include "inkpass/version.h"
#include "io/image_io.h"
#include "support/test_support.h"

namespace inkpass {
namespace {

const std::vector<std::string> kCommands = {"diff", "info",     "convert", "render",
                                            "comp", "validate", "nodes",   "tam",
                                            "view", "farm",     "golden"};

// Each subcommand on a line of its own under "Subcommands:" (a word found anywhere in the
// help, such as "render" in an option's text, would not do).
TEST(Cli, HelpListsEverySubcommand) {
  const auto r = test::run_inkpass({"--help"});
  EXPECT_EQ(r.exit_code, 0);
  const size_t section = r.out.find("\nSubcommands:\n");
  ASSERT_NE(section, std::string::npos) << r.out;
  for (const auto& c : kCommands)
    EXPECT_NE(r.out.find("\n  " + c + " ", section), std::string::npos) << c;
}

TEST(Cli, VersionEverywhere) {
  const std::string expected = std::string("inkpass ") + kVersion;
  auto r = test::run_inkpass({"--version"});
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find(expected), std::string::npos) << r.out;
  for (const auto& c : kCommands) {
    r = test::run_inkpass({c, "--version"});
    EXPECT_EQ(r.exit_code, 0) << c;
    EXPECT_NE(r.out.find(expected), std::string::npos) << c << ": " << r.out;
    r = test::run_inkpass({c, "--help"});
    EXPECT_EQ(r.exit_code, 0) << c;
    EXPECT_NE(r.out.find("Usage"), std::string::npos) << c << ": " << r.out;
  }
}

TEST(Cli, NoSubcommandIsAUsageError) {
  const auto r = test::run_inkpass({});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--help"), std::string::npos) << r.err;
}

TEST(Cli, UnknownSubcommandIsAUsageError) {
  const auto r = test::run_inkpass({"rendr", "scene.gltf"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("rendr"), std::string::npos) << r.err;
}

TEST(Cli, UnknownOptionIsAUsageError) {
  auto r = test::run_inkpass({"--frobnicate"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--frobnicate"), std::string::npos) << r.err;
  r = test::run_inkpass({"info", "--frobnicate", "x.exr"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--frobnicate"), std::string::npos) << r.err;
}

TEST(Cli, ThreadsMustBeANumber) {
  const auto r = test::run_inkpass({"info", "--threads", "many", "x.exr"});
  EXPECT_EQ(r.exit_code, 2);
}

TEST(Cli, ConvertWritesAViewablePngOfALayer) {
  test::ScratchDir dir;
  const auto in = dir.file("aov.exr");
  {
    Image image(8, 8);
    image.add_channel("light.R").fill(0.18f);
    image.add_channel("light.G").fill(0.18f);
    image.add_channel("light.B").fill(0.18f);
    image.add_channel("Z").fill(5.0f);
    io::write_image(image, in);
  }
  const auto r = test::run_inkpass({"convert", in, dir.file("light.png"), "--layer", "light"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "Saved: '" + dir.file("light.png") + "'\n");
  // The layer's three channels, and only those, through the sRGB display: 18% grey is code
  // value 118 (0.18 encoded is 0.4613).
  io::ReadOptions raw;
  raw.input_colorspace = "Raw";
  const Image png = io::read_image(dir.file("light.png"), raw);
  EXPECT_EQ(png.channel_names(), (std::vector<std::string>{"R", "G", "B"}));
  ASSERT_EQ(png.width(), 8);
  for (const char* c : {"R", "G", "B"})
    EXPECT_FLOAT_EQ(png.plane(c).at(3, 5) * 255.0f, 118.0f) << c;
  const auto bad = test::run_inkpass({"convert", in, dir.file("x.png"), "--layer", "albedo"});
  EXPECT_EQ(bad.exit_code, 3);
  EXPECT_NE(bad.err.find("no layer 'albedo'"), std::string::npos) << bad.err;
}

// A one-channel layer is a grey picture whatever its channel is called: hull.A (which had
// crashed, reading a second channel that is not there), and Z with --data.
TEST(Cli, ConvertWritesAOneChannelLayerAsAGreyPng) {
  test::ScratchDir dir;
  const auto in = dir.file("aov.exr");
  {
    Image image(6, 4);
    Plane& hull = image.add_channel("hull.A");
    for (int y = 0; y < 4; ++y)
      for (int x = 0; x < 6; ++x) hull.at(x, y) = x < 3 ? 1.0f : 0.0f;
    image.add_channel("depth.Z").fill(0.5f);
    io::write_image(image, in);
  }
  io::ReadOptions raw;
  raw.input_colorspace = "Raw";
  for (const char* layer : {"hull", "depth"}) {
    const std::string out = dir.file(std::string(layer) + ".png");
    const auto r = test::run_inkpass({"convert", in, out, "--layer", layer, "--data"});
    ASSERT_EQ(r.exit_code, 0) << layer << ": " << r.err;
    const Image png = io::read_image(out, raw);
    EXPECT_EQ(png.channel_names(), (std::vector<std::string>{"Y"})) << layer;
    ASSERT_EQ(png.width(), 6);
    if (std::string(layer) == "hull") {
      EXPECT_EQ(png.plane("Y").at(1, 2), 1.0f);
      EXPECT_EQ(png.plane("Y").at(4, 2), 0.0f);
    } else {
      EXPECT_FLOAT_EQ(png.plane("Y").at(2, 2) * 255.0f, 128.0f);
    }
  }
  // Through the display transform too: white stays white.
  const auto r = test::run_inkpass({"convert", in, dir.file("shown.png"), "--layer", "hull"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(io::read_image(dir.file("shown.png"), raw).plane("Y").at(0, 0), 1.0f);
}

TEST(Cli, ColorConfigLookupOrder) {
  test::ScratchDir dir;
  const auto in = dir.file("grey.exr");
  Image image(4, 4);
  for (const char* c : {"R", "G", "B"}) image.add_channel(c).fill(0.18f);
  io::write_image(image, in);
  // --colorconfig first: a missing file is named in the error.
  auto r =
      test::run_inkpass({"convert", in, dir.file("a.png"), "--colorconfig", dir.file("none.ocio")});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("none.ocio"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--colorconfig"), std::string::npos) << r.err;
  // Then $OCIO.
  ::setenv("OCIO", dir.file("env.ocio").c_str(), 1);
  r = test::run_inkpass({"convert", in, dir.file("b.png")});
  ::unsetenv("OCIO");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("env.ocio"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("$OCIO"), std::string::npos) << r.err;
  // Then the bundled config.
  r = test::run_inkpass({"convert", in, dir.file("c.png")});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(dir.entries(), (std::vector<std::string>{"c.png", "grey.exr"}));
}

TEST(Cli, InfoDescribesLayers) {
  test::ScratchDir dir;
  const auto in = dir.file("aov.exr");
  Image image(8, 4);
  image.add_channel("N.X");
  image.add_channel("N.Y");
  image.add_channel("N.Z");
  image.add_channel("Z");
  io::write_image(image, in);
  const auto r = test::run_inkpass({"info", in});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("8x4, 4 channels, openexr, zip"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("X:half Y:half Z:half"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace inkpass
