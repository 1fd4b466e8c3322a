// inkpass comp / validate / nodes from the command line: output lines, exit codes, batch
// options (design.md, command line; issue: batch).

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>

#include "graph/graph.h"
#include "io/color.h"
#include "io/image_io.h"
#include "nodes/all_nodes.h"
#include "support/test_support.h"

namespace inkpass {
namespace {

using test::run_inkpass;

class CompCli : public ::testing::Test {
 protected:
  test::ScratchDir dir;

  void SetUp() override {
    for (int frame : {1, 2, 3, 4}) write_frame(frame);
    write_graph("g.jsonc", "1-4");
  }

  void write_frame(int frame) {
    Image image = test::make_gradient_image(24, 16, {"R", "G", "B", "A", "Z"});
    for (auto& c : image.channels())
      for (int y = 0; y < image.height(); ++y)
        for (int x = 0; x < image.width(); ++x) c.plane.at(x, y) += 0.1f * float(frame);
    char name[32];
    std::snprintf(name, sizeof name, "in/shot.%04d.exr", frame);
    std::filesystem::create_directories(dir.path() / "in");
    io::write_image(image, dir.file(name));
  }

  void write_graph(const std::string& name, const std::string& frames) {
    std::ofstream(dir.file(name)) << R"({
  // a small batch graph
  "format": "inkpass-graph", "version": 1, "frames": ")"
                                  << frames << R"(",
  "nodes": {
    "r": {"type": "Read", "params": {"path": "in/shot.####.exr"}},
    "g": {"type": "Grade", "inputs": {"image": "r"}, "params": {"gain": 0.5}},
    "out": {"type": "Write", "inputs": {"image": "g"}, "params": {"path": "out/comp.####.exr"}}
  }
})";
  }

  std::string out(int frame) const {
    char name[32];
    std::snprintf(name, sizeof name, "out/comp.%04d.exr", frame);
    return dir.file(name);
  }

  bool exists(const std::string& path) const { return std::filesystem::exists(path); }
};

TEST_F(CompCli, RunsTheGraphsFramesAndPrintsOneSavedLinePerFile) {
  auto r = run_inkpass({"comp", dir.file("g.jsonc")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::string expected;
  for (int f = 1; f <= 4; ++f)
    expected += "Saved: '" + out(f) + "'\nProgress: " + std::to_string(25 * f) + "% (" +
                std::to_string(f) + "/4 frames)\nALF_PROGRESS " + std::to_string(25 * f) +
                "%\nopenjd_progress: " + std::to_string(25 * f) + "\n";
  EXPECT_EQ(r.out, expected);
  Image result = io::read_image(out(2));
  Image input = io::read_image(dir.file("in/shot.0002.exr"));
  // The Read's main output is the beauty (R,G,B,A): gain 0.5 on R,G,B, A untouched (half
  // precision in the files); Z stays behind in the Read's depth port.
  EXPECT_EQ(result.channel_names(),
            (std::vector<std::string>{"A", "B", "G", "R"}));  // EXR sorts them
  EXPECT_NEAR(result.plane("R").at(5, 5), 0.5f * input.plane("R").at(5, 5), 1e-3);
  EXPECT_EQ(result.plane("A").at(5, 5), input.plane("A").at(5, 5));
}

// A batch keeps only what later frames ask for again (issue 13: memory stays one frame's):
// the still's Read and Grade, which do not depend on the frame, run in the first two frames
// (nothing is kept until two frames' plans show what they share) and come from the cache
// after; everything that depends on the frame runs in every frame and is never kept.
TEST_F(CompCli, ABatchCachesOnlyTheOutputsThatDoNotDependOnTheFrame) {
  std::ofstream(dir.file("still.jsonc")) << R"({ "format": "inkpass-graph", "version": 1,
  "frames": "1-4",
  "nodes": {
    "shot": {"type": "Read", "params": {"path": "in/shot.####.exr"}},
    "still": {"type": "Read", "params": {"path": "in/shot.0001.exr"}},
    "dim": {"type": "Grade", "inputs": {"image": "still"}, "params": {"gain": 0.25}},
    "sum": {"type": "Add", "inputs": {"a": "shot", "b": "dim"}},
    "out": {"type": "Write", "inputs": {"image": "sum"}, "params": {"path": "out/sum.####.exr"}}
  }
})";
  const auto r = run_inkpass({"comp", dir.file("still.jsonc"), "--stats"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto runs_and_hits = [&](const std::string& node) {
    std::istringstream lines(r.err);
    for (std::string line; std::getline(lines, line);) {
      std::istringstream words(line.substr(line.find(']') + 2));
      std::string id, type;
      int runs = -1, hits = -1;
      if (words >> id >> type >> runs >> hits && id == node) return std::pair{runs, hits};
    }
    return std::pair{-1, -1};
  };
  EXPECT_EQ(runs_and_hits("still"), std::pair(2, 2)) << r.err;
  EXPECT_EQ(runs_and_hits("shot"), std::pair(4, 0)) << r.err;
  EXPECT_EQ(runs_and_hits("sum"), std::pair(4, 0)) << r.err;
}

// Generated TAMs are kept in --tam-cache (or $INKPASS_TAM_CACHE) for later runs; a damaged
// cache file is regenerated and replaced; "off" keeps nothing.
TEST_F(CompCli, TamCacheFolderIsFilledReusedAndRepaired) {
  std::ofstream(dir.file("hatch.jsonc")) << R"({ "format": "inkpass-graph", "version": 1,
  "nodes": {
    "r": {"type": "Read", "params": {"path": "in/shot.0001.exr"}},
    "h": {"type": "Hatch", "inputs": {"light": "r"},
          "params": {"tone_table": "measured",
                     "tam": {"tones": 3, "sizes": [16, 32], "candidates": 10}}},
    "out": {"type": "Write", "inputs": {"image": "h"}, "params": {"path": "out/hatch.exr"}}
  }
})";
  const std::string cache = dir.file("cache");
  const auto comp = [&](const std::string& tam_cache) {
    const auto r = run_inkpass({"comp", dir.file("hatch.jsonc"), "--tam-cache", tam_cache});
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return test::read_bytes(dir.file("out/hatch.exr"));
  };
  const auto cache_files = [&] {
    std::vector<std::filesystem::path> files;
    if (exists(cache))
      for (const auto& e : std::filesystem::directory_iterator(cache)) files.push_back(e.path());
    return files;
  };

  const std::string first = comp(cache);
  const auto files = cache_files();
  ASSERT_EQ(files.size(), 1u);
  EXPECT_EQ(files[0].extension(), ".bin");
  const auto size = std::filesystem::file_size(files[0]);

  EXPECT_EQ(comp(cache), first);  // loaded: the same TAM, the same pixels
  std::ofstream(files[0], std::ios::trunc) << "not a TAM";
  EXPECT_EQ(comp(cache), first);
  EXPECT_EQ(cache_files(), files);
  EXPECT_EQ(std::filesystem::file_size(files[0]), size);  // replaced by a whole one

  std::filesystem::remove_all(cache);
  EXPECT_EQ(comp("off"), first);
  EXPECT_FALSE(exists(cache));
}

TEST_F(CompCli, SetChangesAParameterAndFramesOverrideTheGraph) {
  auto r = run_inkpass({"comp", dir.file("g.jsonc"), "--frames", "3", "--set", "g.gain=0.25"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_FALSE(exists(out(1)));
  Image result = io::read_image(out(3));
  Image input = io::read_image(dir.file("in/shot.0003.exr"));
  EXPECT_NEAR(result.plane("G").at(7, 3), 0.25f * input.plane("G").at(7, 3), 1e-3);
}

// Paths in the graph file are relative to the file; a path typed on the command line with
// --set is relative to the current folder, as oiiotool and Nuke's -F take it.
TEST_F(CompCli, SetPathsAreRelativeToTheCurrentFolder) {
  const std::filesystem::path started_in = std::filesystem::current_path();
  std::filesystem::current_path(dir.path() / "in");
  auto r = run_inkpass({"comp", dir.file("g.jsonc"), "--frames", "2", "--set",
                        "r.path=shot.####.exr", "--set", "out.path=here.####.exr"});
  std::filesystem::current_path(started_in);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out.substr(0, r.out.find('\n')), "Saved: '" + dir.file("in/here.0002.exr") + "'");
  EXPECT_TRUE(exists(dir.file("in/here.0002.exr")));
  EXPECT_FALSE(exists(dir.file("here.0002.exr")));
}

// Read takes an EXR's colour as the file says it is (its chromaticities), into the config's
// scene_linear: under the ACES studio config a Rec.709 render becomes ACEScg; a colorspace
// parameter overrides it; data layers are never touched; under the bundled config (Rec.709
// scene_linear) nothing changes.
TEST_F(CompCli, ReadConvertsAnExrsColourFromItsPrimaries) {
  const std::string studio = std::string(INKPASS_SOURCE_DIR) +
                             "/tests/data/ocio/studio-config-v1.0.0_aces-v1.3_ocio-v2.1.ocio";
  Image image(4, 4);
  image.add_channel("R").fill(0.5f);
  image.add_channel("G").fill(0.1f);
  image.add_channel("B").fill(0.02f);
  image.add_channel("A").fill(1.0f);
  image.add_channel("Z").fill(0.5f);
  image.metadata()["chromaticities"] = Chromaticities{};
  io::write_image(image, dir.file("in/rec709.exr"));
  std::ofstream(dir.file("c.jsonc")) << R"({"format": "inkpass-graph", "version": 1, "nodes": {
    "r": {"type": "Read", "params": {"path": "in/rec709.exr"}},
    "out": {"type": "Write", "inputs": {"image": "r"}, "params": {"path": "out/c.exr", "type": "float"}},
    "z": {"type": "Write", "inputs": {"image": "r.depth"}, "params": {"path": "out/z.exr", "type": "float"}}}})";
  auto r = run_inkpass({"comp", dir.file("c.jsonc"), "--colorconfig", studio});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  Image acescg = io::read_image(dir.file("out/c.exr"));
  // The studio config's own "Linear Rec.709 (sRGB)" -> ACEScg.
  Image want(1, 1);
  for (const auto& [c, v] :
       std::vector<std::pair<const char*, float>>{{"R", 0.5f}, {"G", 0.1f}, {"B", 0.02f}})
    want.add_channel(c).fill(v);
  io::set_color_config_override(studio);
  io::colorspace_transform("Linear Rec.709 (sRGB)", "ACEScg")
      .apply(want.plane("R"), want.plane("G"), want.plane("B"));
  io::set_color_config_override("");
  for (const char* c : {"R", "G", "B"})
    EXPECT_NEAR(acescg.plane(c).at(2, 2), want.plane(c).at(0, 0), 2e-4f) << c;
  EXPECT_NE(acescg.plane("R").at(2, 2), 0.5f);
  EXPECT_EQ(io::read_image(dir.file("out/z.exr")).plane("Z").at(2, 2), 0.5f);  // data
  // The parameter says the file is ACEScg already: nothing is converted.
  r = run_inkpass(
      {"comp", dir.file("c.jsonc"), "--colorconfig", studio, "--set", "r.colorspace=ACEScg"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(io::read_image(dir.file("out/c.exr")).plane("R").at(2, 2), 0.5f);
  r = run_inkpass({"validate", dir.file("c.jsonc"), "--set", "r.colorspace=ACEScgg"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("colorspace: the OCIO config has no colour space, alias or role 'ACEScgg'"),
            std::string::npos)
      << r.err;
  // The bundled config's scene_linear is Rec.709: the values stay as they are.
  r = run_inkpass({"comp", dir.file("c.jsonc")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(io::read_image(dir.file("out/c.exr")).plane("G").at(2, 2),
            io::read_image(dir.file("in/rec709.exr")).plane("G").at(2, 2));
}

TEST_F(CompCli, SkipExistingAfterAnInterruptedRunGivesTheSameFiles) {
  // The uninterrupted run, kept aside.
  ASSERT_EQ(run_inkpass({"comp", dir.file("g.jsonc")}).exit_code, 0);
  std::vector<std::string> reference;
  for (int f = 1; f <= 4; ++f) reference.push_back(test::read_bytes(out(f)));
  std::filesystem::remove_all(dir.path() / "out");
  // A run stopped after two frames, then resumed with --skip-existing.
  ASSERT_EQ(run_inkpass({"comp", dir.file("g.jsonc"), "--frames", "1-2"}).exit_code, 0);
  auto stamp = std::filesystem::last_write_time(out(1));
  auto r = run_inkpass({"comp", dir.file("g.jsonc"), "--skip-existing"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("info[skip-existing]: frame 1: output exists, skipped"), std::string::npos)
      << r.err;
  EXPECT_EQ(r.out.find("Saved: '" + out(1) + "'"), std::string::npos);
  EXPECT_NE(r.out.find("Saved: '" + out(3) + "'"), std::string::npos);
  EXPECT_EQ(std::filesystem::last_write_time(out(1)), stamp);
  for (int f = 1; f <= 4; ++f) EXPECT_EQ(test::read_bytes(out(f)), reference[size_t(f - 1)]) << f;
}

// Ctrl-C (SIGINT, 130) and a scheduler's SIGTERM (143): only whole files, and a resumed run
// gives the same bytes as an uninterrupted one.
class CompInterrupt : public CompCli, public ::testing::WithParamInterface<std::pair<int, int>> {};

TEST_P(CompInterrupt, LeavesOnlyWholeFilesAndSkipExistingResumes) {
  const auto [signal_number, expected_exit] = GetParam();
  // Twelve frames: the interrupt, sent the moment frame 2 exists, lands mid-run.
  std::filesystem::create_directories(dir.path() / "big");
  for (int f = 1; f <= 12; ++f) {
    char name[32];
    std::snprintf(name, sizeof name, "big/shot.%04d.exr", f);
    io::write_image(test::make_gradient_image(256, 256, {"R", "G", "B", "A"}), dir.file(name));
  }
  std::ofstream(dir.file("big.jsonc"))
      << R"({"format": "inkpass-graph", "version": 1, "frames": "1-12", "nodes": {
    "r": {"type": "Read", "params": {"path": "big/shot.####.exr"}},
    "b": {"type": "Blur", "inputs": {"image": "r"}, "params": {"sigma_px": 12}},
    "out": {"type": "Write", "inputs": {"image": "b"}, "params": {"path": "out/comp.####.exr"}}}})";
  auto interrupted = test::run_inkpass_until(
      {"comp", dir.file("big.jsonc"), "--threads", "1"}, [&] { return exists(out(2)); },
      signal_number);
  ASSERT_EQ(interrupted.exit_code, expected_exit) << interrupted.err;
  EXPECT_NE(interrupted.err.find("inkpass: interrupted"), std::string::npos);
  // Only whole frames under their final names; no temporary left behind.
  std::vector<std::string> left;
  for (const auto& e : std::filesystem::directory_iterator(dir.path() / "out"))
    left.push_back(e.path().string());
  std::sort(left.begin(), left.end());
  ASSERT_GE(left.size(), 2u);
  ASSERT_LT(left.size(), 12u);
  for (size_t i = 0; i < left.size(); ++i) EXPECT_EQ(left[i], out(int(i) + 1));
  auto resumed = run_inkpass({"comp", dir.file("big.jsonc"), "--skip-existing"});
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  std::vector<std::string> files;
  for (int f = 1; f <= 12; ++f) files.push_back(test::read_bytes(out(f)));
  std::filesystem::remove_all(dir.path() / "out");
  ASSERT_EQ(run_inkpass({"comp", dir.file("big.jsonc")}).exit_code, 0);
  for (int f = 1; f <= 12; ++f) EXPECT_EQ(test::read_bytes(out(f)), files[size_t(f - 1)]) << f;
}

INSTANTIATE_TEST_SUITE_P(Signals, CompInterrupt,
                         ::testing::Values(std::pair(SIGINT, 130), std::pair(SIGTERM, 143)));

TEST_F(CompCli, ReadsOtherRenderersThroughAChannelMap) {
  // Blender Cycles' multilayer names.
  Image cycles = test::make_gradient_image(
      24, 16,
      {"ViewLayer.Combined.R", "ViewLayer.Combined.G", "ViewLayer.Combined.B",
       "ViewLayer.Combined.A", "ViewLayer.Depth.Z"});
  io::write_image(cycles, dir.file("cycles.exr"), [] {
    io::WriteOptions o;
    o.default_type = io::PixelType::float32;
    return o;
  }());
  std::ofstream(dir.file("cycles.jsonc")) << R"({"format": "inkpass-graph", "version": 1, "nodes": {
    "r": {"type": "Read", "params": {"path": "cycles.exr", "channel_map": {
      "beauty.R": "ViewLayer.Combined.R", "beauty.G": "ViewLayer.Combined.G", "beauty.B": "ViewLayer.Combined.B",
      "beauty.A": "ViewLayer.Combined.A", "depth.Z": "ViewLayer.Depth.Z"}}},
    "grey": {"type": "Shuffle", "inputs": {"image": "r.depth", "b": "r"}, "params": {"map": {"R": "Z", "A": "b.A"}}},
    "out": {"type": "Write", "inputs": {"image": "grey"}, "params": {"path": "depth.exr", "type": "float"}}}})";
  auto r = run_inkpass({"comp", dir.file("cycles.jsonc")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  Image result = io::read_image(dir.file("depth.exr"));
  EXPECT_EQ(result.plane("R").at(9, 4), cycles.plane("ViewLayer.Depth.Z").at(9, 4));
  EXPECT_EQ(result.plane("A").at(9, 4), cycles.plane("ViewLayer.Combined.A").at(9, 4));
  // Without the map the depth port has nothing to read, and the message says how to map it.
  std::ofstream(dir.file("nomap.jsonc")) << R"({"format": "inkpass-graph", "version": 1, "nodes": {
    "r": {"type": "Read", "params": {"path": "cycles.exr"}},
    "out": {"type": "Write", "inputs": {"image": "r.depth"}, "params": {"path": "depth.exr"}}}})";
  auto unmapped = run_inkpass({"comp", dir.file("nomap.jsonc")});
  EXPECT_EQ(unmapped.exit_code, 2);
  EXPECT_NE(
      unmapped.err.find("error[channel-missing]: node 'r' (Read): output 'depth' is linked, but " +
                        dir.file("cycles.exr") + " has no Z"),
      std::string::npos)
      << unmapped.err;
}

// preset blender reads a Cycles multilayer EXR with no channel_map: light is Cbright as
// Cycles splits it (DiffDir + DiffInd); ports Cycles has no pass for (uvd, hull) read as
// unlinked where the input is optional, with a warning that says what the node does instead,
// and are an error where it is required. A whole layer maps at once, and a misspelt file
// channel gets a did-you-mean.
TEST_F(CompCli, ReadsABlenderCyclesFileWithThePreset) {
  std::vector<std::string> names;
  for (const char* pass : {"Combined.R", "Combined.G", "Combined.B", "Combined.A", "Depth.Z",
                           "Normal.X",   "Normal.Y",   "Normal.Z",   "UV.U",       "UV.V",
                           "UV.A",       "DiffCol.R",  "DiffCol.G",  "DiffCol.B",  "DiffDir.R",
                           "DiffDir.G",  "DiffDir.B",  "DiffInd.R",  "DiffInd.G",  "DiffInd.B"})
    names.push_back(std::string("Shot.") + pass);
  Image cycles = test::make_gradient_image(24, 16, names);
  io::WriteOptions float_exr;
  float_exr.default_type = io::PixelType::float32;
  io::write_image(cycles, dir.file("cycles.exr"), float_exr);
  std::ofstream(dir.file("blender.jsonc"))
      << R"({"format": "inkpass-graph", "version": 1, "nodes": {
    "aovs": {"type": "Read", "params": {"path": "cycles.exr", "preset": "blender", "view_layer": "Shot"}},
    "hatch": {"type": "Hatch", "inputs": {"light": "aovs.light", "uv": "aovs.uv", "uvd": "aovs.uvd", "alpha": "aovs.beauty"},
              "params": {"space": "uv"}},
    "ink": {"type": "Outline", "inputs": {"depth": "aovs.depth", "normal": "aovs.normal", "hull": "aovs.hull"}},
    "comp": {"type": "Over", "inputs": {"fg": "ink", "bg": "hatch"}},
    "out": {"type": "Write", "inputs": {"image": "comp"}, "params": {"path": "toon.png"}},
    "light": {"type": "Write", "inputs": {"image": "aovs.light"}, "params": {"path": "light.exr", "type": "float"}}}})";
  auto r = run_inkpass({"comp", dir.file("blender.jsonc")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("warning[input-unfed]: node 'hatch' (Hatch): input 'uvd' links to "
                       "'aovs.uvd', which node 'aovs' (Read) cannot give (output 'uvd' is linked, "
                       "but " +
                       dir.file("cycles.exr") +
                       " has no pass for it (Blender's Cycles writes none)), so it is read as "
                       "unlinked: UV derivatives"),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("warning[input-unfed]: node 'ink' (Outline): input 'hull'"),
            std::string::npos)
      << r.err;
  const Image light = io::read_image(dir.file("light.exr"));
  for (const char* c : {"R", "G", "B"})
    EXPECT_EQ(light.plane(c).at(7, 5), cycles.plane(std::string("Shot.DiffDir.") + c).at(7, 5) +
                                           cycles.plane(std::string("Shot.DiffInd.") + c).at(7, 5))
        << c;
  EXPECT_TRUE(exists(dir.file("toon.png")));

  // A required input on a port the file cannot feed is an error, at the Read.
  std::ofstream(dir.file("hull.jsonc")) << R"({"format": "inkpass-graph", "version": 1, "nodes": {
    "aovs": {"type": "Read", "params": {"path": "cycles.exr", "preset": "blender", "view_layer": "Shot"}},
    "out": {"type": "Write", "inputs": {"image": "aovs.hull"}, "params": {"path": "hull.png"}}}})";
  r = run_inkpass({"validate", dir.file("hull.jsonc")});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("error[channel-missing]: node 'aovs' (Read): output 'hull' is linked"),
            std::string::npos)
      << r.err;

  // Whole layers, and a misspelt channel.
  std::ofstream(dir.file("layers.jsonc")) << R"({"format": "inkpass-graph", "version": 1, "nodes": {
    "aovs": {"type": "Read", "params": {"path": "cycles.exr", "channel_map": {
      "beauty": "Shot.Combined", "albedo": "Shot.DiffCol", "depth.Z": "Shot.Deph.Z"}}},
    "out": {"type": "Write", "inputs": {"image": "aovs.albedo"}, "params": {"path": "albedo.exr", "type": "float"}}}})";
  r = run_inkpass({"validate", dir.file("layers.jsonc")});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(
      r.err.find("channel_map: 'depth.Z' maps to 'Shot.Deph.Z', which " + dir.file("cycles.exr") +
                 " does not have\n  hint: did you mean "
                 "'Shot.Depth.Z'?"),
      std::string::npos)
      << r.err;
  r = run_inkpass({"comp", dir.file("layers.jsonc"), "--set",
                   "aovs.channel_map={\"beauty\": "
                   "\"Shot.Combined\", \"albedo\": \"Shot.DiffCol\"}"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(io::read_image(dir.file("albedo.exr")).plane("G").at(3, 3),
            cycles.plane("Shot.DiffCol.G").at(3, 3));
}

// Renders from before the UVd channels took Blender's names (UVd.dUdx.. then, UVd.X.. now)
// still feed Read's uvd port.
TEST_F(CompCli, ReadTakesTheUvdNamesOfEarlierRenders) {
  Image old = test::make_gradient_image(8, 8, {"UVd.dUdx", "UVd.dUdy", "UVd.dVdx", "UVd.dVdy"});
  io::WriteOptions float_exr;
  float_exr.default_type = io::PixelType::float32;
  io::write_image(old, dir.file("old.exr"), float_exr);
  std::ofstream(dir.file("old.jsonc")) << R"({"format": "inkpass-graph", "version": 1, "nodes": {
    "r": {"type": "Read", "params": {"path": "old.exr"}},
    "out": {"type": "Write", "inputs": {"image": "r.uvd"}, "params": {"path": "uvd.exr", "type": "float", "data": true}}}})";
  const auto r = run_inkpass({"comp", dir.file("old.jsonc")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Image uvd = io::read_image(dir.file("uvd.exr"));
  EXPECT_EQ(uvd.plane("dVdy").at(5, 2), old.plane("UVd.dVdy").at(5, 2));
  EXPECT_EQ(uvd.plane("dUdx").at(1, 6), old.plane("UVd.dUdx").at(1, 6));
}

TEST_F(CompCli, MissingFrameModes) {
  std::filesystem::remove(dir.file("in/shot.0003.exr"));
  auto error = run_inkpass({"comp", dir.file("g.jsonc")});
  EXPECT_EQ(error.exit_code, 1);
  EXPECT_NE(error.err.find("error[file-missing]: node 'r' (Read): frame 3: " +
                           dir.file("in/shot.0003.exr") + " does not exist"),
            std::string::npos)
      << error.err;
  EXPECT_FALSE(exists(out(4)));  // stopped at the failed frame

  auto hold = run_inkpass({"comp", dir.file("g.jsonc"), "--missing-frame", "hold"});
  ASSERT_EQ(hold.exit_code, 0) << hold.err;
  EXPECT_NE(hold.err.find("warning[file-missing]"), std::string::npos);
  EXPECT_EQ(test::read_bytes(out(3)), test::read_bytes(out(2)));

  auto black = run_inkpass({"comp", dir.file("g.jsonc"), "--missing-frame", "black"});
  ASSERT_EQ(black.exit_code, 0) << black.err;
  Image image = io::read_image(out(3));
  EXPECT_EQ(image.channel_names(), (std::vector<std::string>{"A", "B", "G", "R"}));

  for (const auto& c : image.channels()) EXPECT_EQ(c.plane.at(3, 3), 0.0f) << c.name;
}

TEST_F(CompCli, HoldTakesTheNearestLaterFrameWhenNoEarlierExists) {
  std::filesystem::remove(dir.file("in/shot.0001.exr"));
  auto hold = run_inkpass({"comp", dir.file("g.jsonc"), "--missing-frame", "hold"});
  ASSERT_EQ(hold.exit_code, 0) << hold.err;
  EXPECT_NE(hold.err.find("frame 1: " + dir.file("in/shot.0001.exr") +
                          " does not exist; holding frame 2"),
            std::string::npos)
      << hold.err;
  EXPECT_EQ(test::read_bytes(out(1)), test::read_bytes(out(2)));
}

TEST_F(CompCli, AMissingFileWithoutAFrameNumberIsMissingForEveryFrame) {
  std::ofstream(dir.file("still.jsonc")) << R"({
  "format": "inkpass-graph", "version": 1, "frames": "1-2",
  "nodes": {
    "r": {"type": "Read", "params": {"path": "in/plate.exr"}},
    "out": {"type": "Write", "inputs": {"image": "r"}, "params": {"path": "out/still.####.exr"}}
  }
})";
  auto hold = run_inkpass({"comp", dir.file("still.jsonc"), "--missing-frame", "hold"});
  EXPECT_EQ(hold.exit_code, 1);
  EXPECT_NE(hold.err.find("still.jsonc:4:46: error[file-missing]: node 'r' (Read): frame 1: " +
                          dir.file("in/plate.exr") +
                          " does not exist\n  hint: no other frame "
                          "of the run exists either"),
            std::string::npos)
      << hold.err;
}

// Each scheduler's stock progress parser reads inkpass's lines with no wrapper: Deadline's
// CommandLine plugin regex, Tractor's ALF_PROGRESS and Open Job Description's
// openjd_progress. A skipped and a failed frame are finished frames, so the run ends at
// 100% although it exits 1.
TEST_F(CompCli, ProgressLinesParseForDeadlineTractorAndOpenJobDescription) {
  ASSERT_EQ(run_inkpass({"comp", dir.file("g.jsonc"), "--frames", "1"}).exit_code, 0);
  std::filesystem::remove(dir.file("in/shot.0003.exr"));
  auto r = run_inkpass({"comp", dir.file("g.jsonc"), "--skip-bad-frames", "--skip-existing"});
  EXPECT_EQ(r.exit_code, 1);
  const std::regex deadline(R"(Progress: (\d+)%)");  // searched anywhere in the line
  const std::regex alf(R"(^ALF_PROGRESS (\d+)%)");
  const std::regex openjd(R"(^openjd_progress: (.+)$)");
  std::vector<int> seen_deadline, seen_alf;
  std::vector<double> seen_openjd;
  std::istringstream lines(r.out);
  std::string line;
  std::smatch m;
  while (std::getline(lines, line)) {
    if (std::regex_search(line, m, deadline)) seen_deadline.push_back(std::stoi(m[1]));
    if (std::regex_search(line, m, alf)) seen_alf.push_back(std::stoi(m[1]));
    if (std::regex_search(line, m, openjd)) seen_openjd.push_back(std::stod(m[1]));
  }
  // Frame 1 skipped, 2 written, 3 failed, 4 written: four lines each, the last at 100%.
  EXPECT_EQ(seen_deadline, (std::vector<int>{25, 50, 75, 100})) << r.out;
  EXPECT_EQ(seen_alf, seen_deadline) << r.out;
  EXPECT_EQ(seen_openjd, (std::vector<double>{25, 50, 75, 100})) << r.out;
}

TEST_F(CompCli, SkipBadFramesGoesOnAndStillExitsOne) {
  std::filesystem::remove(dir.file("in/shot.0002.exr"));
  auto r = run_inkpass({"comp", dir.file("g.jsonc"), "--skip-bad-frames"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(exists(out(1)));
  EXPECT_FALSE(exists(out(2)));
  EXPECT_TRUE(exists(out(3)));
  EXPECT_TRUE(exists(out(4)));
  EXPECT_NE(r.err.find("error[frames-failed]: 1 of 4 frames failed"), std::string::npos) << r.err;
}

// A batch overlaps its frames (one writes while the next computes and the one after reads),
// but it ends at its first failed frame as a serial one does: every frame before it is
// written, none after it, whatever was already read or computed. Here frame 2's write fails
// (its name is a folder) while frame 3 computes and frame 4 reads.
TEST_F(CompCli, ABatchEndsAtItsFirstFailedFrameWithNothingWrittenAfterIt) {
  for (int f : {5, 6}) write_frame(f);
  write_graph("g.jsonc", "1-6");
  std::filesystem::create_directories(out(2));
  auto r = run_inkpass({"comp", dir.file("g.jsonc")});
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_TRUE(exists(out(1)));
  for (int f : {3, 4, 5, 6}) EXPECT_FALSE(exists(out(f))) << f;
  EXPECT_EQ(r.out.find("comp.0003"), std::string::npos) << r.out;
  EXPECT_NE(r.err.find("error[frame-failed]: frame 2 failed"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("frame 3"), std::string::npos) << r.err;
  // Nothing is left beside the outputs: no temporary of an abandoned frame.
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir.path() / "out")) {
    ++files;
    EXPECT_TRUE(e.path() == out(1) || e.path() == out(2)) << e.path();
  }
  EXPECT_EQ(files, 2);

  auto go_on = run_inkpass({"comp", dir.file("g.jsonc"), "--skip-bad-frames"});
  EXPECT_EQ(go_on.exit_code, 1) << go_on.err;
  for (int f : {1, 3, 4, 5, 6}) EXPECT_TRUE(exists(out(f))) << f;
  EXPECT_NE(go_on.err.find("error[frames-failed]: 1 of 6 frames failed"), std::string::npos)
      << go_on.err;
}

// Frames leave the pipeline in order, so the Saved and progress lines are in frame order
// even with several frames at once.
TEST_F(CompCli, FramesAreReportedInOrderWithSeveralAtOnce) {
  for (int f = 5; f <= 9; ++f) write_frame(f);
  write_graph("g.jsonc", "1-9");
  auto r = run_inkpass({"comp", dir.file("g.jsonc"), "--parallel-frames", "2", "--threads", "2"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::vector<std::string> saved;
  std::istringstream lines(r.out);
  for (std::string line; std::getline(lines, line);)
    if (line.rfind("Saved: ", 0) == 0) saved.push_back(line);
  std::vector<std::string> expected;
  for (int f = 1; f <= 9; ++f) expected.push_back("Saved: '" + out(f) + "'");
  EXPECT_EQ(saved, expected) << r.out;
}

TEST_F(CompCli, NoClobberRefusesBeforeAnyFrame) {
  std::filesystem::create_directories(dir.path() / "out");
  test::write_bytes(out(3), "keep me");
  auto r = run_inkpass({"comp", dir.file("g.jsonc"), "--no-clobber"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(
      r.err.find("error[no-clobber]: '" + out(3) + "' exists and --no-clobber is set (frame 3)"),
      std::string::npos)
      << r.err;
  EXPECT_FALSE(exists(out(1)));
  EXPECT_EQ(test::read_bytes(out(3)), "keep me");
}

TEST_F(CompCli, ParallelFramesGiveTheSameFiles) {
  ASSERT_EQ(run_inkpass({"comp", dir.file("g.jsonc")}).exit_code, 0);
  std::vector<std::string> serial;
  for (int f = 1; f <= 4; ++f) serial.push_back(test::read_bytes(out(f)));
  auto r = run_inkpass({"comp", dir.file("g.jsonc"), "--parallel-frames", "3", "--threads", "2"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (int f = 1; f <= 4; ++f) EXPECT_EQ(test::read_bytes(out(f)), serial[size_t(f - 1)]) << f;
}

TEST_F(CompCli, ExitCodesForGraphAndInputProblems) {
  std::ofstream(dir.file("bad.jsonc")) << R"({"format": "inkpass-graph", "version": 1, "nodes": {
  "r": {"type": "Read", "params": {"path": "in/shot.####.exr"}},
  "out": {"type": "Write", "inputs": {"image": "r"}, "params": {"path": "o.####.exr", "compresion": "none"}}}})";
  auto graph_error = run_inkpass({"comp", dir.file("bad.jsonc"), "--frames", "1"});
  EXPECT_EQ(graph_error.exit_code, 2);
  EXPECT_EQ(graph_error.err,
            "inkpass: " + dir.file("bad.jsonc") +
                ":3:87: error[param-unknown]: node 'out' (Write) has no parameter 'compresion'\n"
                "  hint: did you mean 'compression'?\n");
  EXPECT_EQ(graph_error.out, "");

  test::write_bytes(dir.file("in/shot.0001.exr"),
                    "v/1\x01 not really an EXR file at all, just bytes");
  auto malformed = run_inkpass({"comp", dir.file("g.jsonc"), "--frames", "1"});
  EXPECT_EQ(malformed.exit_code, 3) << malformed.err;
  EXPECT_NE(malformed.err.find(dir.file("in/shot.0001.exr")), std::string::npos) << malformed.err;
  EXPECT_FALSE(exists(out(1)));

  auto missing_graph = run_inkpass({"comp", dir.file("nope.jsonc")});
  EXPECT_EQ(missing_graph.exit_code, 2);
  EXPECT_EQ(missing_graph.err, "inkpass: " + dir.file("nope.jsonc") +
                                   ": error[graph-unreadable]: cannot open the graph file\n");
}

// Validation is cheap: it checks Hatch's TAM parameters without generating the TAM, which
// only running does (issue 11). The TAM cache folder shows which one happened.
TEST_F(CompCli, ValidateNeverGeneratesATam) {
  const std::string toon = std::string(INKPASS_SOURCE_DIR) + "/samples/graphs/toon.jsonc";
  const std::string aovs =
      "aovs.path=" + std::string(INKPASS_SOURCE_DIR) + "/tests/data/comp/still_life_128x96.exr";
  const std::string cache = dir.file("tam-cache");
  auto validated = run_inkpass({"validate", toon, "--set", aovs, "--tam-cache", cache});
  ASSERT_EQ(validated.exit_code, 0) << validated.err;
  EXPECT_FALSE(exists(cache) && !std::filesystem::is_empty(cache));
  auto ran = run_inkpass({"comp", toon, "--set", aovs, "--set", "out.path=" + dir.file("t.png"),
                          "--tam-cache", cache});
  ASSERT_EQ(ran.exit_code, 0) << ran.err;
  EXPECT_TRUE(exists(cache) && !std::filesystem::is_empty(cache));
}

TEST_F(CompCli, ValidateReportsOkOrEveryProblem) {
  auto ok = run_inkpass({"validate", dir.file("g.jsonc")});
  EXPECT_EQ(ok.exit_code, 0) << ok.err;
  // 24x16 RGBA read and graded: rows padded to 32 floats, two images of 8 KiB at once.
  EXPECT_EQ(ok.out, dir.file("g.jsonc") +
                        ": ok (3 nodes in 3 passes, 4 frames checked, images up to 16 KiB at "
                        "once)\n");
  std::ofstream(dir.file("two.jsonc")) << R"({"format": "inkpass-graph", "version": 1, "nodes": {
  "r": {"type": "Read", "params": {"path": "in/shot.####.exr"}},
  "b": {"type": "Blurr", "inputs": {"image": "r"}},
  "out": {"type": "Write", "inputs": {"image": "r"}, "params": {"path": "o.####.exr", "bits": 12.5}}}})";
  auto bad = run_inkpass({"validate", dir.file("two.jsonc")});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find(":3:17: error[node-type-unknown]: node 'b' has unknown type 'Blurr'"),
            std::string::npos)
      << bad.err;
  EXPECT_NE(
      bad.err.find(
          ":4:95: error[param-type]: node 'out' (Write): parameter 'bits': expected an integer"),
      std::string::npos)
      << bad.err;
  EXPECT_EQ(bad.out, "");
}

TEST(NodeReference, EveryNodePortAndParamHasADocString) {
  const auto& specs = nodes::registry().specs();
  EXPECT_GE(specs.size(), 14u);
  for (const auto* s : specs) {
    EXPECT_FALSE(s->doc.empty()) << s->type;
    EXPECT_FALSE(s->category.empty()) << s->type;
    EXPECT_TRUE(s->make) << s->type;
    for (const auto& i : s->inputs) EXPECT_FALSE(i.doc.empty()) << s->type << "." << i.name;
    for (const auto& o : s->outputs) EXPECT_FALSE(o.doc.empty()) << s->type << "." << o.name;
    for (const auto& p : s->params) {
      EXPECT_FALSE(p.doc.empty()) << s->type << "." << p.name;
      if (!p.default_value.is_null()) {
        auto problem = graph::check_param_value(p, p.default_value);
        EXPECT_FALSE(problem.has_value()) << s->type << "." << p.name << ": default is invalid";
      }
    }
    if (s->kind == graph::NodeKind::pixel) {
      EXPECT_EQ(s->outputs.size(), 1u) << s->type << ": pixel nodes have one output";
    }
  }
}

TEST(NodeReference, CommandPrintsTextMarkdownAndSchema) {
  auto text = run_inkpass({"nodes", "Blur"});
  ASSERT_EQ(text.exit_code, 0);
  EXPECT_NE(text.out.find("Blur  (filter, stencil)"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("param  sigma_px (number, default 2.0, [0, 200])"), std::string::npos)
      << text.out;
  auto unknown = run_inkpass({"nodes", "Blurr"});
  EXPECT_EQ(unknown.exit_code, 2);
  EXPECT_EQ(
      unknown.err,
      "inkpass: error[node-type-unknown]: no node type 'Blurr'\n  hint: did you mean 'Blur'?\n");
  auto markdown = run_inkpass({"nodes", "--markdown"});
  ASSERT_EQ(markdown.exit_code, 0);
  for (const auto* s : nodes::registry().specs())
    EXPECT_NE(markdown.out.find("## " + s->type + "\n"), std::string::npos) << s->type;
  // Every table row has its header's cells: a '|' inside a cell (a choice "hsl | rgb") is
  // escaped, or GitHub's Markdown splits the row.
  {
    std::istringstream lines(markdown.out);
    std::string line;
    int header_cells = -1;
    auto cells = [](const std::string& row) {
      int n = 0;
      for (size_t i = 0; i < row.size(); ++i) n += row[i] == '|' && (i == 0 || row[i - 1] != '\\');
      return n;
    };
    while (std::getline(lines, line)) {
      if (line.empty() || line[0] != '|') {
        header_cells = -1;
        continue;
      }
      if (header_cells < 0) header_cells = cells(line);
      EXPECT_EQ(cells(line), header_cells) << line;
    }
  }
  // docs/nodes.md is this output, kept in the repo; regenerate it with
  // `inkpass nodes --markdown > docs/nodes.md` when a spec changes.
  EXPECT_EQ(markdown.out, test::read_bytes(std::string(INKPASS_SOURCE_DIR) + "/docs/nodes.md"))
      << "docs/nodes.md is out of date: run inkpass nodes --markdown > docs/nodes.md";
  auto schema = run_inkpass({"nodes", "--json-schema"});

  ASSERT_EQ(schema.exit_code, 0);
  auto json = nlohmann::json::parse(schema.out);
  EXPECT_EQ(json["properties"]["format"]["const"], "inkpass-graph");
  EXPECT_EQ(json["properties"]["nodes"]["additionalProperties"]["allOf"].size(),
            nodes::registry().specs().size());
}

// Docs must run: every ```jsonc block of the README and of docs/ that holds a graph
// validates, with each Read pointed at a render of the sample scene (the docs' own render
// paths are examples).
TEST(Docs, EveryGraphInTheReadmeAndDocsValidates) {
  test::ScratchDir dir;
  const std::string aovs = dir.file("aovs.exr");
  const auto render =
      run_inkpass({"render", std::string(INKPASS_SOURCE_DIR) + "/samples/scenes/still_life.gltf",
                   "-o", aovs, "--size", "32x24"});
  ASSERT_EQ(render.exit_code, 0) << render.err;
  // The same render under Blender Cycles' names, for graphs that read with preset blender.
  const std::string cycles = dir.file("cycles.exr");
  {
    const Image ours = io::read_image(aovs);
    Image theirs(ours.width(), ours.height());
    for (const auto& [from, to] :
         std::vector<std::pair<std::string, std::string>>{{"R", "Combined.R"},
                                                          {"G", "Combined.G"},
                                                          {"B", "Combined.B"},
                                                          {"A", "Combined.A"},
                                                          {"Z", "Depth.Z"},
                                                          {"N.X", "Normal.X"},
                                                          {"N.Y", "Normal.Y"},
                                                          {"N.Z", "Normal.Z"},
                                                          {"UV.U", "UV.U"},
                                                          {"UV.V", "UV.V"},
                                                          {"albedo.R", "DiffCol.R"},
                                                          {"albedo.G", "DiffCol.G"},
                                                          {"albedo.B", "DiffCol.B"},
                                                          {"light.R", "DiffDir.R"},
                                                          {"light.G", "DiffDir.G"},
                                                          {"light.B", "DiffDir.B"},
                                                          {"light.R", "DiffInd.R"},
                                                          {"light.G", "DiffInd.G"},
                                                          {"light.B", "DiffInd.B"}})
      theirs.add_channel("ViewLayer." + to) = ours.plane(from);
    io::write_image(theirs, cycles);
  }
  std::vector<std::filesystem::path> pages = {std::filesystem::path(INKPASS_SOURCE_DIR) /
                                              "README.md"};
  for (const auto& e :
       std::filesystem::directory_iterator(std::filesystem::path(INKPASS_SOURCE_DIR) / "docs"))
    if (e.path().extension() == ".md") pages.push_back(e.path());
  int graphs = 0;
  for (const auto& page : pages) {
    std::istringstream lines(test::read_bytes(page.string()));
    std::string line, block;
    int line_number = 0, block_start = 0;
    bool in_block = false;
    while (std::getline(lines, line)) {
      ++line_number;
      if (!in_block && line.rfind("```jsonc", 0) == 0) {
        in_block = true;
        block.clear();
        block_start = line_number + 1;
        continue;
      }
      if (!in_block) continue;
      if (line.rfind("```", 0) != 0) {
        block += line + "\n";
        continue;
      }
      in_block = false;
      if (block.find("\"inkpass-graph\"") == std::string::npos) continue;
      ++graphs;
      const std::string where = page.filename().string() + ":" + std::to_string(block_start);
      const std::string file = dir.file("doc" + std::to_string(graphs) + ".jsonc");
      test::write_bytes(file, block);
      const auto json = nlohmann::json::parse(block, nullptr, /*allow_exceptions=*/false,
                                              /*ignore_comments=*/true);
      ASSERT_TRUE(json.is_object()) << where << " is not JSON with comments";
      std::vector<std::string> args = {"validate", file, "--frames", "1"};
      for (const auto& [id, node] : json["nodes"].items())
        if (node.value("type", "") == "Read") {
          const bool blender =
              node.contains("params") && node["params"].value("preset", "") == "blender";
          args.push_back("--set");
          args.push_back(id + ".path=" + (blender ? cycles : aovs));
        }
      const auto r = run_inkpass(args);
      EXPECT_EQ(r.exit_code, 0) << where << ":\n" << r.err << block;
    }
  }
  // The README's two examples and design.md's toon graph, at least.
  EXPECT_GE(graphs, 3);
}

}  // namespace
}  // namespace inkpass
