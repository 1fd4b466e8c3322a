// inkpass tam: the files and manifest it writes, and one-line usage errors (exit 2) with no
// output for bad parameters or an unwritable folder.

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "io/image_io.h"
#include "support/test_support.h"

namespace inkpass {
namespace {

namespace fs = std::filesystem;

TEST(TamCli, WritesImagesThresholdMapsAndManifest) {
  test::ScratchDir dir;
  const std::string out = dir.file("tam");
  const auto r = test::run_inkpass({"tam", "-o", out, "--tones", "3", "--sizes", "32,64",
                                    "--candidates", "20", "--seed", "5", "--threads", "2"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream in(out + "/tam.json");
  const auto manifest = nlohmann::json::parse(in);
  EXPECT_EQ(manifest["format"], "inkpass-tam");
  EXPECT_EQ(manifest["params"]["tones"], 3);
  EXPECT_EQ(manifest["params"]["seed"], 5);
  ASSERT_EQ(manifest["images"].size(), 6u);
  for (const auto& image : manifest["images"]) {
    const std::string file = out + "/" + image["file"].get<std::string>();
    ASSERT_TRUE(fs::exists(file)) << file;
    io::ReadOptions raw;
    raw.input_colorspace = "Raw";  // the files hold coverage as data, not sRGB-encoded colour
    const Image read = io::read_image(file, raw);
    EXPECT_EQ(read.width(), image["size"].get<int>());
    EXPECT_NEAR(image["measured_tone"].get<double>(), image["target"].get<double>(), 0.01);
    // The 8-bit file holds the measured tone to within its quantisation.
    double sum = 0;
    const Plane& p = read.channels()[0].plane;
    for (int y = 0; y < p.height(); ++y)
      for (int x = 0; x < p.width(); ++x) sum += p.at(x, y);
    EXPECT_NEAR(1 - sum / (p.width() * p.height()), image["measured_tone"].get<double>(), 0.003);
  }
  ASSERT_EQ(manifest["threshold_maps"].size(), 2u);
  for (const auto& t : manifest["threshold_maps"])
    EXPECT_TRUE(fs::exists(out + "/" + t["file"].get<std::string>()));
  EXPECT_TRUE(fs::exists(out + "/contact_sheet.png"));
  EXPECT_NE(r.out.find("tam.json"), std::string::npos);

  // EXR output, the same pixels for the same seed.
  const std::string exr = dir.file("exr");
  const auto e =
      test::run_inkpass({"tam", "-o", exr, "--tones", "3", "--sizes", "32,64", "--candidates", "20",
                         "--seed", "5", "--format", "exr", "--threads", "1"});
  ASSERT_EQ(e.exit_code, 0) << e.err;
  std::ifstream exr_in(exr + "/tam.json");
  const auto exr_manifest = nlohmann::json::parse(exr_in);
  EXPECT_EQ(exr_manifest["images"][5]["measured_tone"], manifest["images"][5]["measured_tone"]);
  EXPECT_TRUE(fs::exists(exr + "/tone2_64.exr"));
  EXPECT_TRUE(fs::exists(exr + "/threshold_64.exr"));
}

TEST(TamCli, BadParametersAreUsageErrorsWithNoOutput) {
  test::ScratchDir dir;
  const std::string out = dir.file("tam");
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"--tones", "1"}, "tones must be 2.."},
      {{"--sizes", "64,32"}, "sizes must increase"},
      {{"--sizes", "32,48"}, "powers of two"},
      {{"--width-px", "0"}, "width_px must be > 0"},
      {{"--length-min", "0.6", "--length-max", "0.3"}, "stroke lengths"},
      {{"--style", "crayon"}, "'style'"},
      {{"--format", "tiff"}, "unknown image format"},
  };
  for (const auto& [args, expected] : cases) {
    std::vector<std::string> argv = {"tam", "-o", out};
    argv.insert(argv.end(), args.begin(), args.end());
    const auto r = test::run_inkpass(argv);
    EXPECT_EQ(r.exit_code, 2) << args[0] << ": " << r.err;
    EXPECT_NE(r.err.find(expected), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "one line: " << r.err;
    EXPECT_FALSE(fs::exists(out)) << args[0];
  }
  // Unknown keys in a parameter file are named.
  test::write_bytes(dir.file("p.json"), R"({"tones": 4, "widht_px": 2})");
  const auto r = test::run_inkpass({"tam", "-o", out, "--params", dir.file("p.json")});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("unknown key 'widht_px'"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

TEST(TamCli, UnwritableOutputIsAUsageError) {
  test::ScratchDir dir;
  test::write_bytes(dir.file("file"), "x");
  // A folder cannot be made under a regular file (whoever runs the test, root included).
  const auto r = test::run_inkpass({"tam", "-o", dir.file("file") + "/tam", "--tones", "2"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("error[tam-output]"), std::string::npos) << r.err;
  const auto s = test::run_inkpass({"tam", "-o", dir.file("file")});
  EXPECT_EQ(s.exit_code, 2);
  EXPECT_NE(s.err.find("is not a folder"), std::string::npos) << s.err;
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"file"});
}

}  // namespace
}  // namespace inkpass
