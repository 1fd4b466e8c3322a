// `inkpass diff` end to end: the built binary on EXRs written here.

#include <OpenImageIO/imagebufalgo.h>
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "core/image.h"
#include "io/image_io.h"
#include "support/test_support.h"

namespace inkpass {
namespace {

using test::CliResult;
using test::run_inkpass;
using test::ScratchDir;

Image constant_image(int width, int height, const std::vector<std::string>& channels, float value) {
  Image image(width, height);
  for (const auto& name : channels) image.add_channel(name).fill(value);
  return image;
}

// float32 so the values the tests reason about are the values in the file.
void write_exr(const Image& image, const std::string& path) {
  io::WriteOptions options;
  options.default_type = io::PixelType::float32;
  io::write_image(image, path, options);
}

// A tiled texture (EXR or TIFF, by the name) with every MIP level, made from `image` as
// maketx makes textures.
void write_texture(const Image& image, const std::string& path) {
  const std::string flat = path + ".flat.exr";
  write_exr(image, flat);
  OIIO::ImageSpec config;
  config.tile_width = config.tile_height = 16;
  ASSERT_TRUE(
      OIIO::ImageBufAlgo::make_texture(OIIO::ImageBufAlgo::MakeTxTexture, flat, path, config))
      << OIIO::geterror();
}

// A noise image, each channel times its scale: pixels of every value, as renders have.
Image noise_image(int width, int height, std::array<float, 3> scale) {
  std::mt19937 random(7);
  std::uniform_real_distribution<float> value(0.0f, 1.0f);
  Image image(width, height);
  const char* names[] = {"R", "G", "B"};
  for (int c = 0; c < 3; ++c) image.add_channel(names[c]);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x)
      for (int c = 0; c < 3; ++c) image.plane(names[c]).at(x, y) = value(random) * scale[size_t(c)];
  return image;
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

std::string last_line(const std::string& text) {
  const auto lines = lines_of(text);
  return lines.empty() ? "" : lines.back();
}

CliResult diff(const std::string& a, const std::string& b, std::vector<std::string> options = {}) {
  std::vector<std::string> args = {"diff"};
  args.insert(args.end(), options.begin(), options.end());
  args.push_back(a);
  args.push_back(b);
  return run_inkpass(args);
}

// Two R,G,B files, 6x3, equal except G at (3, 1): 0.5 in A, 0.75 in B.
struct RgbPair {
  ScratchDir dir;
  std::string a = dir.file("a.exr");
  std::string b = dir.file("b.exr");
  RgbPair() {
    const Image image = constant_image(6, 3, {"R", "G", "B"}, 0.5f);
    Image other = image;
    other.plane("G").at(3, 1) = 0.75f;
    write_exr(image, a);
    write_exr(other, b);
  }
};

TEST(DiffCli, IdenticalFilesPass) {
  ScratchDir dir;
  const std::string a = dir.file("a.exr"), b = dir.file("b.exr");
  const Image image = test::make_gradient_image(16, 8, {"R", "G", "B", "N.X"});
  write_exr(image, a);
  write_exr(image, b);
  const CliResult r = diff(a, b);
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_EQ(lines_of(r.out).front(), "Comparing \"" + a + "\" and \"" + b + "\"");
  EXPECT_NE(r.out.find("Max error = 0\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("0 NaN/Inf mismatches"), std::string::npos) << r.out;
  EXPECT_EQ(last_line(r.out), "PASS");
}

TEST(DiffCli, ReportNamesTheMaxErrorAndCounts) {
  const RgbPair files;
  const CliResult r = diff(files.a, files.b);
  EXPECT_EQ(r.exit_code, 2) << r.out << r.err;
  EXPECT_NE(r.out.find("  Max error = 0.25 @ (3, 1, G)  values are 0.5 vs 0.75\n"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("  1 pixels (5.56%) over 1e-06\n  1 pixels (5.56%) over 1e-06\n"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("  Mean error = 0.00462963\n"), std::string::npos) << r.out;  // 0.25 / 54
  EXPECT_EQ(last_line(r.out), "FAILURE");
}

TEST(DiffCli, PerChannelReportIsAnAlignedTable) {
  const RgbPair files;
  const CliResult r = diff(files.a, files.b);
  const auto lines = lines_of(r.out);
  ASSERT_GE(lines.size(), 5u) << r.out;
  // Header and one row per channel, in the file's channel order (EXR sorts them by name).
  EXPECT_EQ(lines[1].rfind("  channel", 0), 0u) << r.out;
  EXPECT_EQ(lines[2].rfind("  B ", 0), 0u) << r.out;
  EXPECT_EQ(lines[3].rfind("  G ", 0), 0u) << r.out;
  EXPECT_EQ(lines[4].rfind("  R ", 0), 0u) << r.out;
  for (int i = 2; i <= 4; ++i) EXPECT_EQ(lines[i].size(), lines[1].size()) << r.out;
  // Right-aligned: the last column's heading and values end in the same place.
  EXPECT_EQ(lines[1].substr(lines[1].size() - 7), "NaN/Inf");
  EXPECT_EQ(lines[3].back(), '0');
  EXPECT_NE(lines[3].find("0.25"), std::string::npos);
  EXPECT_NE(lines[3].find("(3, 1)"), std::string::npos);
  EXPECT_NE(lines[3].find("1 (5.56%)"), std::string::npos);
  EXPECT_NE(lines[2].find("0 (0%)"), std::string::npos);
  EXPECT_EQ(lines[2].find("(3, 1)"), std::string::npos);
}

TEST(DiffCli, WarningExitsOne) {
  const RgbPair files;
  const CliResult r = diff(files.a, files.b, {"--fail", "0.5", "--warn", "0.1"});
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_NE(r.out.find("1 pixels (5.56%) over 0.1"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("0 pixels (0%) over 0.5"), std::string::npos) << r.out;
  EXPECT_EQ(last_line(r.out), "WARNING");
}

TEST(DiffCli, QuietPrintsOnlyTheVerdict) {
  const RgbPair files;
  EXPECT_EQ(diff(files.a, files.b, {"-q"}).out, "FAILURE\n");
  const CliResult r = diff(files.a, files.b, {"--quiet", "--fail", "0.5"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(r.out, "WARNING\n");
}

// One file pair for every threshold: ten pixels of Y = 1, one of them 3 in B. Its error
// is 2, its relative error 2 / ((1 + 3) / 2) = 1, and it is 10% of the pixels.
class DiffThresholds : public ::testing::Test {
 protected:
  void SetUp() override {
    Image image = constant_image(10, 1, {"Y"}, 1.0f);
    write_exr(image, a);
    image.plane("Y").at(4, 0) = 3.0f;
    write_exr(image, b);
  }
  void expect_exit(const std::vector<std::string>& options, int code) {
    const CliResult r = diff(a, b, options);
    std::string args;
    for (const auto& o : options) args += o + " ";
    EXPECT_EQ(r.exit_code, code) << args << "\n" << r.out << r.err;
  }
  ScratchDir dir;
  std::string a = dir.file("a.exr");
  std::string b = dir.file("b.exr");
};

TEST_F(DiffThresholds, Fail) {
  expect_exit({"--warn", "5", "--fail", "2"}, 0);
  expect_exit({"--warn", "5", "--fail", "1.999"}, 2);
}

TEST_F(DiffThresholds, Warn) {
  expect_exit({"--fail", "5", "--warn", "2"}, 0);
  expect_exit({"--fail", "5", "--warn", "1.999"}, 1);
}

TEST_F(DiffThresholds, FailPercent) {
  expect_exit({"--warn", "5", "--failpercent", "10"}, 0);
  expect_exit({"--warn", "5", "--failpercent", "9.99"}, 2);
}

TEST_F(DiffThresholds, WarnPercent) {
  expect_exit({"--fail", "5", "--warnpercent", "10"}, 0);
  expect_exit({"--fail", "5", "--warnpercent", "9.99"}, 1);
}

TEST_F(DiffThresholds, HardFail) {
  expect_exit({"--warn", "5", "--failpercent", "50", "--hardfail", "2"}, 0);
  expect_exit({"--warn", "5", "--failpercent", "50", "--hardfail", "1.999"}, 2);
}

TEST_F(DiffThresholds, HardWarn) {
  expect_exit({"--fail", "5", "--warnpercent", "50", "--hardwarn", "2"}, 0);
  expect_exit({"--fail", "5", "--warnpercent", "50", "--hardwarn", "1.999"}, 1);
}

TEST_F(DiffThresholds, FailRelative) {
  expect_exit({"--warn", "5", "--failrelative", "1"}, 0);
  expect_exit({"--warn", "5", "--failrelative", "0.999"}, 2);
}

TEST_F(DiffThresholds, WarnRelative) {
  expect_exit({"--fail", "5", "--warnrelative", "1"}, 0);
  expect_exit({"--fail", "5", "--warnrelative", "0.999"}, 1);
}

TEST_F(DiffThresholds, AllowFailures) {
  expect_exit({"--allowfailures", "1"}, 0);
  expect_exit({"--allowfailures", "0"}, 2);
}

// idiff's own command lines work unchanged: single-dash options (CLI11 alone read
// "-hardfail" as -h, printed the help and exited 0, so an idiff-style golden check passed
// without comparing anything), an unknown single-dash word is a usage error, and a usage
// error never shares FAILURE's exit code 2.
TEST_F(DiffThresholds, IdiffSpellingsMeanWhatTheyMeanInIdiff) {
  const CliResult idiff_style =
      run_inkpass({"diff", "-fail", "0.004", "-failpercent", "0.02", "-hardfail", "0.012", "-warn",
                   "0.002", "-abs", "-scale", "2", "-od", "-o", dir.file("d.exr"), a, b});
  const CliResult long_style = run_inkpass({"diff", "--fail", "0.004", "--failpercent", "0.02",
                                            "--hardfail", "0.012", "--warn", "0.002", a, b});
  EXPECT_EQ(idiff_style.exit_code, long_style.exit_code) << idiff_style.err;
  EXPECT_EQ(idiff_style.out, long_style.out);
  EXPECT_EQ(idiff_style.out.find("Usage"), std::string::npos) << idiff_style.out;
  EXPECT_NE(idiff_style.out.find("Max error"), std::string::npos) << idiff_style.out;
  const CliResult hardwarn = run_inkpass({"diff", "-hardwarn", "1e-9", a, b});
  EXPECT_EQ(hardwarn.out.find("Usage"), std::string::npos) << hardwarn.out;
  EXPECT_NE(hardwarn.out.find("Max error"), std::string::npos) << hardwarn.out;

  const CliResult typo = run_inkpass({"diff", "-hardfial", "0.012", a, b});
  EXPECT_EQ(typo.exit_code, 64);
  EXPECT_EQ(typo.out, "");
  EXPECT_NE(typo.err.find("unknown option '-hardfial'"), std::string::npos) << typo.err;
  const CliResult missing = run_inkpass({"diff", a});
  EXPECT_EQ(missing.exit_code, 64) << missing.err;
  EXPECT_EQ(run_inkpass({"diff", "--help"}).exit_code, 0);
  // Negative numbers are values, not options; other commands keep exit 2 for usage errors.
  EXPECT_EQ(run_inkpass({"diff", "--scale", "-2", a, a}).exit_code, 0);
  EXPECT_EQ(run_inkpass({"info", "--bogus", a}).exit_code, 2);
}

TEST_F(DiffThresholds, OutOfRangeNumbersAreUsageErrors) {
  for (const std::vector<std::string>& options :
       std::vector<std::vector<std::string>>{{"--fail", "-1"},
                                             {"--hardfail", "nan"},
                                             {"--failpercent", "101"},
                                             {"--warnpercent", "-0.5"},
                                             {"--allowfailures", "-2"},
                                             {"--warn", "abc"}}) {
    const CliResult r = diff(a, b, options);
    // 64, not inkpass's usual 2: for diff, 2 is FAILURE, a verdict.
    EXPECT_EQ(r.exit_code, 64) << options[0] << " " << options[1];
    EXPECT_EQ(r.out, "") << options[0] << " " << options[1];
    EXPECT_NE(r.err.find(options[0]), std::string::npos) << r.err;
  }
  expect_exit({"--hardfail", "inf", "--failpercent", "100", "--warnpercent", "100"}, 0);
}

TEST(DiffCli, NanAgainstANumberFailsWhateverTheThresholds) {
  ScratchDir dir;
  const std::string a = dir.file("a.exr"), b = dir.file("b.exr");
  Image image = constant_image(4, 4, {"R", "Z"}, 0.5f);
  write_exr(image, a);
  image.plane("Z").at(2, 3) = std::numeric_limits<float>::quiet_NaN();
  write_exr(image, b);
  const CliResult r =
      diff(a, b,
           {"--fail", "1e30", "--warn", "1e30", "--hardfail", "1e30", "--hardwarn", "1e30",
            "--failpercent", "100", "--warnpercent", "100", "--allowfailures", "100"});
  EXPECT_EQ(r.exit_code, 2) << r.out << r.err;
  EXPECT_NE(r.out.find("  1 NaN/Inf mismatches\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Max error = inf @ (2, 3, Z)  values are 0.5 vs nan"), std::string::npos)
      << r.out;
  EXPECT_EQ(last_line(r.out), "FAILURE");
}

TEST(DiffCli, NanInBothFilesPasses) {
  ScratchDir dir;
  const std::string a = dir.file("a.exr"), b = dir.file("b.exr");
  Image image = constant_image(4, 4, {"Z"}, 0.5f);
  image.plane("Z").at(1, 1) = std::numeric_limits<float>::quiet_NaN();
  image.plane("Z").at(2, 1) = std::numeric_limits<float>::infinity();
  write_exr(image, a);
  write_exr(image, b);
  const CliResult r = diff(a, b);
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("  0 NaN/Inf mismatches\n"), std::string::npos) << r.out;
}

TEST(DiffCli, ChannelsLimitTheComparison) {
  ScratchDir dir;
  const std::string a = dir.file("a.exr"), b = dir.file("b.exr");
  Image image = constant_image(5, 5, {"R", "G", "B", "N.X"}, 0.25f);
  write_exr(image, a);
  image.plane("B").at(0, 4) = 1.0f;
  write_exr(image, b);
  EXPECT_EQ(diff(a, b).exit_code, 2);
  const CliResult subset = diff(a, b, {"--channels", "R,N.X"});
  EXPECT_EQ(subset.exit_code, 0) << subset.out << subset.err;
  const auto lines = lines_of(subset.out);
  ASSERT_GE(lines.size(), 4u);
  EXPECT_EQ(lines[2].rfind("  R ", 0), 0u) << subset.out;
  EXPECT_EQ(lines[3].rfind("  N.X ", 0), 0u) << subset.out;
  EXPECT_EQ(subset.out.find("  B "), std::string::npos) << subset.out;

  const CliResult empty = diff(a, b, {"--channels", ","});
  EXPECT_EQ(empty.exit_code, 64);
  EXPECT_NE(empty.err.find("names no channel"), std::string::npos) << empty.err;
}

TEST(DiffCli, ChannelAbsentFromOneFileExitsThree) {
  ScratchDir dir;
  const std::string a = dir.file("a.exr"), b = dir.file("b.exr");
  write_exr(constant_image(3, 3, {"R", "G", "Q"}, 0.0f), a);
  write_exr(constant_image(3, 3, {"R", "G"}, 0.0f), b);
  const CliResult r = diff(a, b, {"--channels", "R,Q"});
  EXPECT_EQ(r.exit_code, 3) << r.out << r.err;
  EXPECT_NE(r.err.find("'Q'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(b), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find(a + ":"), std::string::npos) << r.err;
}

TEST(DiffCli, DifferentChannelSetsExitThreeNamingTheDifference) {
  ScratchDir dir;
  const std::string a = dir.file("a.exr"), b = dir.file("b.exr");
  write_exr(constant_image(3, 3, {"R", "G", "B"}, 0.0f), a);
  write_exr(constant_image(3, 3, {"R", "G", "Z", "N.X"}, 0.0f), b);
  const CliResult r = diff(a, b);
  EXPECT_EQ(r.exit_code, 3) << r.out << r.err;
  EXPECT_NE(r.err.find("only in \"" + a + "\": B"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("only in \"" + b + "\": "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("N.X"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("Z"), std::string::npos) << r.err;
}

TEST(DiffCli, SameChannelsInAnotherOrderAreComparedByName) {
  ScratchDir dir;
  const std::string a = dir.file("a.exr"), b = dir.file("b.exr");
  Image first = constant_image(3, 2, {"R", "G", "B"}, 0.0f);
  Image second = constant_image(3, 2, {"B", "R", "G"}, 0.0f);
  first.plane("G").fill(0.5f);
  second.plane("G").fill(0.5f);
  write_exr(first, a);
  write_exr(second, b);
  const CliResult r = diff(a, b);
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
}

TEST(DiffCli, DifferentSizesExitThreeNamingBoth) {
  ScratchDir dir;
  const std::string a = dir.file("a.exr"), b = dir.file("b.exr");
  write_exr(constant_image(4, 2, {"R"}, 0.0f), a);
  write_exr(constant_image(4, 3, {"R"}, 0.0f), b);
  const CliResult r = diff(a, b);
  EXPECT_EQ(r.exit_code, 3) << r.out << r.err;
  EXPECT_NE(r.err.find("differ in size"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("4x2"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("4x3"), std::string::npos) << r.err;
}

TEST(DiffCli, MissingFileExitsFour) {
  const RgbPair files;
  const std::string missing = files.dir.file("nope.exr");
  const CliResult r = diff(files.a, missing);
  EXPECT_EQ(r.exit_code, 4) << r.out << r.err;
  EXPECT_NE(r.err.find(missing), std::string::npos) << r.err;
  EXPECT_EQ(diff(missing, files.b).exit_code, 4);
}

TEST(DiffCli, RandomBytesNamedExrExitFour) {
  const RgbPair files;
  const std::string junk = files.dir.file("junk.exr");
  std::mt19937 rng(7);
  std::string bytes(4096, '\0');
  for (char& c : bytes) c = char(rng() & 0xff);
  test::write_bytes(junk, bytes);
  const CliResult r = diff(junk, files.b);
  EXPECT_EQ(r.exit_code, 4) << r.out << r.err;
  EXPECT_NE(r.err.find(junk), std::string::npos) << r.err;
}

TEST(DiffCli, OutWritesTheSignedDifference) {
  const RgbPair files;
  const std::string out = files.dir.file("diff.exr");
  const CliResult r = diff(files.a, files.b, {"-o", out});
  EXPECT_EQ(r.exit_code, 2) << r.out << r.err;
  const Image d = io::read_image(out);
  EXPECT_EQ(d.width(), 6);
  EXPECT_EQ(d.height(), 3);
  EXPECT_EQ(d.find("G")->at(3, 1), -0.25f);
  EXPECT_EQ(d.find("G")->at(2, 1), 0.0f);
  EXPECT_EQ(d.find("R")->at(3, 1), 0.0f);
}

TEST(DiffCli, OutWithAbsAndScaleOfTheComparedChannels) {
  const RgbPair files;
  const std::string out = files.dir.file("diff.exr");
  const CliResult r =
      diff(files.a, files.b, {"--out", out, "--abs", "--scale", "3", "--channels", "G,B"});
  EXPECT_EQ(r.exit_code, 2) << r.out << r.err;
  const Image d = io::read_image(out);
  EXPECT_EQ(d.channels().size(), 2u);
  EXPECT_FALSE(d.has_channel("R"));
  EXPECT_EQ(d.plane("G").at(3, 1), 0.75f);
  EXPECT_EQ(d.plane("B").at(3, 1), 0.0f);
}

// idiff's rule: -od writes when the max error is not 0, whatever the verdict.
TEST(DiffCli, OdWritesTheDifferenceOnlyWhenTheImagesDiffer) {
  const RgbPair files;
  const std::string out = files.dir.file("diff.exr");
  EXPECT_EQ(diff(files.a, files.a, {"--od", "-o", out}).exit_code, 0);
  EXPECT_FALSE(std::filesystem::exists(out));
  EXPECT_EQ(diff(files.a, files.b, {"--fail", "1", "--warn", "1", "--od", "-o", out}).exit_code, 0);
  EXPECT_TRUE(std::filesystem::exists(out));
}

// -a compares every MIP level, each reported under its size; without it, level 0 only and a
// note that says so. Files with different level counts cannot be compared level by level.
// EXR levels go through inkpass's reader (the C core, every chunk checked), TIFF's through OIIO.
class DiffMipLevels : public ::testing::TestWithParam<std::string> {};

TEST_P(DiffMipLevels, AllComparesEveryMipLevel) {
  ScratchDir dir;
  const std::string a = dir.file("a." + GetParam()), b = dir.file("b." + GetParam());
  write_texture(noise_image(16, 16, {1, 1, 1}), a);
  write_texture(noise_image(16, 16, {1, 1.1f, 1}), b);
  const CliResult same = diff(a, a, {"-a"});
  EXPECT_EQ(same.exit_code, 0) << same.out << same.err;
  for (const char* level : {"MIP level 0: 16 x 16", "MIP level 4: 1 x 1"})
    EXPECT_NE(same.out.find(level), std::string::npos) << same.out;
  const CliResult first = diff(a, a);
  EXPECT_NE(first.out.find("Only compared MIP level 0 (of 5 and 5 levels)"), std::string::npos)
      << first.out;
  // Level 0 differs in G; so does every level below it.
  const CliResult differ = diff(a, b, {"-a", "--channels", "G", "--fail", "0.2", "--warn", "0.2"});
  EXPECT_EQ(differ.exit_code, 0) << differ.out;
  EXPECT_EQ(diff(a, b, {"-a", "--channels", "R,B"}).exit_code, 0);
  EXPECT_EQ(diff(a, b, {"-a", "--channels", "G"}).exit_code, 2);
  write_exr(noise_image(16, 16, {1, 1, 1}), dir.file("flat.exr"));
  const CliResult levels = diff(a, dir.file("flat.exr"), {"-a"});
  EXPECT_EQ(levels.exit_code, 3);
  EXPECT_NE(levels.err.find("error[diff-mip-levels]"), std::string::npos) << levels.err;
  EXPECT_EQ(diff(a, dir.file("flat.exr")).exit_code, 0);  // level 0 is the same image
}

INSTANTIATE_TEST_SUITE_P(Formats, DiffMipLevels, ::testing::Values("exr", "tif"));

// -p fails what a viewer would see (Yee 2004) and reports the count; a change below the
// threshold of visibility passes -p's test, though not the numeric one.
TEST(DiffCli, PerceptualFailsWhatAViewerWouldSee) {
  ScratchDir dir;
  write_exr(constant_image(16, 16, {"B", "G", "R"}, 0.5f), dir.file("grey.exr"));
  write_exr(constant_image(16, 16, {"B", "G", "R"}, 0.6f), dir.file("brighter.exr"));
  write_exr(constant_image(16, 16, {"B", "G", "R"}, 0.505f), dir.file("barely.exr"));
  const std::string grey = dir.file("grey.exr");
  const CliResult seen = diff(grey, dir.file("brighter.exr"), {"-p", "--fail", "1", "--warn", "1"});
  EXPECT_EQ(seen.exit_code, 2) << seen.out;
  EXPECT_NE(seen.out.find("256 pixels (100%) failed the perceptual test"), std::string::npos)
      << seen.out;
  const CliResult unseen = diff(grey, dir.file("barely.exr"), {"-p", "--fail", "1", "--warn", "1"});
  EXPECT_EQ(unseen.exit_code, 0) << unseen.out;
  EXPECT_NE(unseen.out.find("0 pixels (0%) failed the perceptual test"), std::string::npos)
      << unseen.out;
  // Perceptual failures are tolerated as numeric ones are.
  EXPECT_EQ(diff(grey, dir.file("brighter.exr"),
                 {"-p", "--fail", "1", "--warn", "1", "--allowfailures", "256"})
                .exit_code,
            0);
}

// --idiff-compat against idiff itself (openimageio-tools, 2.4.7 on Debian 12): on pairs made
// to hit each place idiff's verdict departs from inkpass's, the same exit code and the same
// stdout, report included. The default mode's verdicts on the same pairs are the ones
// docs/conventions.md gives.
CliResult run_idiff(const std::vector<std::string>& args, const ScratchDir& dir) {
  std::string command = "idiff";
  for (const auto& a : args) command += " '" + a + "'";
  command += " 2>" + dir.file("idiff.err");
  CliResult r;
  FILE* pipe = ::popen(command.c_str(), "r");
  if (!pipe) return r;
  char buffer[4096];
  for (size_t n; (n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0;) r.out.append(buffer, n);
  const int status = ::pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.err = test::read_bytes(dir.file("idiff.err"));
  return r;
}

TEST(DiffIdiffCompat, VerdictsAndReportsEqualIdiffs) {
  if (std::system("idiff --help >/dev/null 2>&1") != 0) {
    if (const char* require = std::getenv("INKPASS_REQUIRE_OPTIONAL_TESTS");
        require && std::string(require) == "1")
      FAIL() << "idiff is not installed (openimageio-tools), and optional tests are required";
    GTEST_SKIP() << "idiff is not installed (openimageio-tools): install it to compare";
  }
  ScratchDir dir;
  const Image base = constant_image(4, 4, {"R", "G", "B"}, 0.5f);
  write_exr(base, dir.file("base.exr"));
  auto variant = [&](const std::string& name, const std::function<void(Image&)>& change,
                     const Image& from) {
    Image image = from;
    change(image);
    write_exr(image, dir.file(name));
    return dir.file(name);
  };
  const std::string one_off = variant(
      "one_off.exr", [](Image& i) { i.plane("R").at(1, 2) = 0.6f; }, base);
  const std::string three_off = variant(
      "three_off.exr",
      [](Image& i) {
        for (int x = 0; x < 3; ++x) i.plane("G").at(x, 1) = 0.6f;
      },
      base);
  const std::string nan_pixel = variant(
      "nan.exr", [](Image& i) { i.plane("B").at(2, 2) = std::numeric_limits<float>::quiet_NaN(); },
      base);
  const std::string two_inf = variant(
      "inf.exr",
      [](Image& i) {
        i.plane("B").at(0, 0) = std::numeric_limits<float>::infinity();
        i.plane("B").at(3, 3) = std::numeric_limits<float>::infinity();
      },
      base);
  write_exr(constant_image(8, 4, {"R", "G", "B"}, 0.0f), dir.file("wide.exr"));
  write_exr(constant_image(4, 4, {"R", "G", "B"}, 0.0f), dir.file("black.exr"));
  write_exr(constant_image(4, 4, {"R", "G", "B", "A"}, 0.0f), dir.file("black_alpha.exr"));
  // An 8-bit PNG of code values, and a float EXR holding code / 255 as OIIO reads it.
  Image codes(4, 4);
  for (const char* c : {"R", "G", "B"}) {
    Plane& p = codes.add_channel(c);
    for (int y = 0; y < 4; ++y)
      for (int x = 0; x < 4; ++x) p.at(x, y) = float(40 * x + 10 * y + 7) * (1.0f / 255);
  }
  io::WriteOptions raw_png;
  raw_png.data = true;
  io::write_image(codes, dir.file("codes.png"), raw_png);
  write_exr(codes, dir.file("codes.exr"));

  // -p: a hue checker against another; noise against a colour-shifted copy (values near the
  // threshold everywhere); a grey step, which idiff 2.4.7's -p does not see (its luminance
  // test reads a channel that is not there) and Yee's does.
  Image checker_a(32, 32), checker_b(32, 32);
  for (const char* c : {"R", "G", "B"}) {
    checker_a.add_channel(c);
    checker_b.add_channel(c);
  }
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x < 32; ++x) {
      const bool dark = (x / 4 + y / 4) % 2;
      checker_a.plane("R").at(x, y) = dark ? 0.2f : 0.8f;
      checker_a.plane("G").at(x, y) = dark ? 0.5f : 0.3f;
      checker_a.plane("B").at(x, y) = dark ? 0.1f : 0.3f;
      checker_b.plane("R").at(x, y) = dark ? 0.2f : 0.3f;
      checker_b.plane("G").at(x, y) = dark ? 0.5f : 0.8f;
      checker_b.plane("B").at(x, y) = dark ? 0.1f : 0.3f;
    }
  write_exr(checker_a, dir.file("checker_a.exr"));
  write_exr(checker_b, dir.file("checker_b.exr"));
  write_exr(noise_image(32, 32, {1, 1, 1}), dir.file("noise.exr"));
  write_exr(noise_image(32, 32, {0.9f, 1.1f, 1}), dir.file("noise_shifted.exr"));
  write_exr(constant_image(4, 4, {"R", "G", "B"}, 0.6f), dir.file("grey_step.exr"));
  // -a: two parts (subimages), the second differing; MIP-mapped textures.
  Image parts_same =
      constant_image(4, 4, {"R", "G", "B", "diffuse.R", "diffuse.G", "diffuse.B"}, 0.5f);
  Image parts_other = parts_same;
  parts_other.plane("diffuse.G").fill(0.6f);
  io::WriteOptions multipart;
  multipart.default_type = io::PixelType::float32;
  multipart.exr_multipart = true;
  io::write_image(parts_same, dir.file("parts_same.exr"), multipart);
  io::write_image(parts_other, dir.file("parts_other.exr"), multipart);
  write_texture(noise_image(32, 32, {1, 1, 1}), dir.file("mip.exr"));
  write_texture(noise_image(32, 32, {1, 1.05f, 1}), dir.file("mip_other.exr"));

  struct Case {
    std::string a, b;
    std::vector<std::string> options;
    int idiff_exit;    // what idiff 2.4.7 gives (checked here against the binary)
    int inkpass_exit;  // inkpass's own mode on the same pair
  };
  const std::string b = dir.file("base.exr");
  const std::vector<Case> cases = {
      {b, b, {}, 0, 0},
      {b, one_off, {}, 2, 2},
      // Warnings with no failure: idiff passes; inkpass warns.
      {b, three_off, {"-fail", "0.3", "-warn", "0.03"}, 0, 1},
      // Failures failpercent tolerates, and warnings at the default threshold.
      {b, three_off, {"-fail", "0.03", "-failpercent", "25"}, 1, 1},
      // A hard threshold is not looked at while allowfailures covers the failures.
      {b, one_off, {"-hardfail", "0.05", "-allowfailures", "1"}, 0, 2},
      {b, one_off, {"-fail", "0.01", "-failrelative", "0.5"}, 0, 1},
      // No size check: black 4x4 against black 8x4; RGB against RGBA with A = 0.
      {dir.file("black.exr"), dir.file("wide.exr"), {}, 0, 3},
      {dir.file("black.exr"), dir.file("black_alpha.exr"), {}, 0, 3},
      // One NaN is no failure to idiff; two infinities are.
      {b, nan_pixel, {}, 0, 2},
      {b, two_inf, {}, 2, 2},
      // 8-bit values as stored: the PNG equals code / 255 to idiff; inkpass linearises it.
      {dir.file("codes.png"), dir.file("codes.exr"), {}, 0, 2},
      // -p's line in the report, and its failures judged against failpercent.
      {dir.file("checker_a.exr"),
       dir.file("checker_b.exr"),
       {"-p", "-failpercent", "99", "-warnpercent", "0"},
       1,
       1},
      {dir.file("noise.exr"), dir.file("noise_shifted.exr"), {"-p", "-failpercent", "90"}, 2, 2},
      {b, dir.file("grey_step.exr"), {"-p", "-fail", "1"}, 0, 2},
      // Only subimage 0 without -a (inkpass reads every part, always); every one with it.
      {dir.file("parts_same.exr"), dir.file("parts_other.exr"), {}, 0, 2},
      {dir.file("parts_same.exr"), dir.file("parts_other.exr"), {"-a"}, 2, 2},
      {b, dir.file("parts_same.exr"), {"-a"}, 2, 3},
      // MIP levels: level 0 alone without -a; every level with it; a file with levels
      // against one without (idiff's exit 3, inkpass's diff-mip-levels).
      {dir.file("mip.exr"),
       dir.file("mip_other.exr"),
       {"-a", "-failpercent", "100", "-warnpercent", "0"},
       1,
       1},
      {dir.file("mip.exr"), dir.file("noise.exr"), {}, 0, 0},
      {dir.file("mip.exr"), dir.file("noise.exr"), {"-a"}, 3, 3},
  };
  for (const auto& c : cases) {
    std::vector<std::string> args = c.options;
    args.push_back(c.a);
    args.push_back(c.b);
    const CliResult idiff = run_idiff(args, dir);
    std::vector<std::string> compat = {"diff", "--idiff-compat"};
    compat.insert(compat.end(), args.begin(), args.end());
    const CliResult ours = run_inkpass(compat);
    const std::string what = c.a + " vs " + c.b;
    EXPECT_EQ(idiff.exit_code, c.idiff_exit) << what << "\n" << idiff.out << idiff.err;
    EXPECT_EQ(ours.exit_code, idiff.exit_code) << what << "\n" << ours.out << ours.err;
    EXPECT_EQ(ours.out, idiff.out) << what;
    EXPECT_EQ(ours.err, idiff.err) << what;
    std::vector<std::string> own = {"diff"};
    own.insert(own.end(), args.begin(), args.end());
    EXPECT_EQ(run_inkpass(own).exit_code, c.inkpass_exit) << what;
  }
  // -q: nothing on stdout, FAILURE on stderr, as idiff.
  const CliResult quiet = run_inkpass({"diff", "--idiff-compat", "-q", b, one_off});
  EXPECT_EQ(quiet.exit_code, 2);
  EXPECT_EQ(quiet.out, "");
  EXPECT_EQ(quiet.err, "FAILURE\n");
  EXPECT_EQ(run_idiff({"-q", b, one_off}, dir).err, "FAILURE\n");
  // -od writes the difference whenever the images differ at all, PASS or not, as idiff.
  for (const bool compat : {true, false}) {
    const std::string out = dir.file(compat ? "od_compat.exr" : "od_own.exr");
    std::vector<std::string> args = {"diff", "-fail", "1", "-warn", "1", "-od", "-o", out};
    if (compat) args.insert(args.begin() + 1, "--idiff-compat");
    args.push_back(b);
    args.push_back(one_off);
    EXPECT_EQ(run_inkpass(args).exit_code, 0);
    EXPECT_TRUE(std::filesystem::exists(out)) << out;
  }
  ASSERT_EQ(
      run_idiff({"-fail", "1", "-od", "-o", dir.file("od_idiff.exr"), b, one_off}, dir).exit_code,
      0);
  EXPECT_TRUE(std::filesystem::exists(dir.file("od_idiff.exr")));
  EXPECT_EQ(run_inkpass({"diff", "-fail", "0", "-warn", "0", dir.file("od_idiff.exr"),
                         dir.file("od_compat.exr")})
                .exit_code,
            0);
  // A damaged MIP level is refused before OIIO reads any level, with or without -a: the
  // last chunks of a texture are its smallest levels.
  std::string cut = test::read_bytes(dir.file("mip.exr"));
  cut.resize(cut.size() - 40);
  test::write_bytes(dir.file("mip_cut.exr"), cut);
  for (const char* all : {"-a", "-q"}) {
    const CliResult refused =
        run_inkpass({"diff", "--idiff-compat", all, dir.file("mip.exr"), dir.file("mip_cut.exr")});
    EXPECT_EQ(refused.exit_code, 4) << refused.out << refused.err;
    EXPECT_NE(refused.err.find("mip_cut.exr"), std::string::npos) << refused.err;
  }
  // A damaged file is refused by inkpass's own reader (every chunk checked) before OIIO's,
  // which sits on OpenEXR's C++ reader, sees it: exit 4, idiff's code for a file error.
  std::string damaged = test::read_bytes(one_off);
  damaged.resize(damaged.size() * 2 / 3);
  test::write_bytes(dir.file("damaged.exr"), damaged);
  const CliResult bad = run_inkpass({"diff", "--idiff-compat", b, dir.file("damaged.exr")});
  EXPECT_EQ(bad.exit_code, 4) << bad.err;
  EXPECT_NE(bad.err.find(dir.file("damaged.exr")), std::string::npos) << bad.err;
  const CliResult channels = run_inkpass({"diff", "--idiff-compat", "--channels", "R", b, one_off});
  EXPECT_EQ(channels.exit_code, 64);
  EXPECT_NE(channels.err.find("--channels cannot be used with --idiff-compat"), std::string::npos)
      << channels.err;
}

}  // namespace
}  // namespace inkpass
