// Bad input found by the hardening probe (issue 18), each with the exit code and message the
// CLI contract promises: inputs never overwritten, non-finite and huge values refused before
// any work, headers that claim absurd sizes refused before any allocation, graphs of 100,000
// nodes, control characters shown as escapes.

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "core/diagnostics.h"
#include "graph/engine.h"
#include "graph/graph.h"
#include "io/image_io.h"
#include "nodes/all_nodes.h"
#include "nodes/node_test_support.h"
#include "support/test_support.h"

namespace inkpass {
namespace {
namespace fs = std::filesystem;
using test::run_inkpass;

class Hardening : public ::testing::Test {
 protected:
  test::ScratchDir dir;
  std::string image = dir.file("a.exr");
  void SetUp() override {
    io::write_image(test::make_gradient_image(16, 8, {"R", "G", "B"}), image);
  }
};

TEST_F(Hardening, ConvertNeverWritesOverItsInput) {
  const std::string before = test::read_bytes(image);
  fs::create_hard_link(image, dir.file("link.exr"));
  for (const std::string& out : {image, dir.file("link.exr"), dir.file("./a.exr")}) {
    auto r = run_inkpass({"convert", image, out, "--type", "half"});
    EXPECT_EQ(r.exit_code, 2) << out << ": " << r.err;
    EXPECT_NE(r.err.find("error[write-over-input]"), std::string::npos) << r.err;
  }
  EXPECT_EQ(test::read_bytes(image), before);
}

TEST_F(Hardening, DiffNeverWritesItsDifferenceOverAnInput) {
  io::write_image(test::make_gradient_image(16, 8, {"R", "G", "B"}), dir.file("b.exr"));
  const std::string before = test::read_bytes(image);
  for (const std::string& out : {image, dir.file("b.exr")}) {
    auto r = run_inkpass({"diff", image, dir.file("b.exr"), "-o", out});
    EXPECT_EQ(r.exit_code, 64) << r.err;  // diff's usage errors (2 is its FAILURE)
    EXPECT_NE(r.err.find("error[write-over-input]"), std::string::npos) << r.err;
  }
  EXPECT_EQ(test::read_bytes(image), before);
}

// NaN and infinities cannot reach an 8-bit file as they are: comp's Write and convert say
// how many pixels they sanitised (a frame that silently turned black or white hides a
// broken graph), write NaN as 0 and clamp infinities, and still succeed.
TEST_F(Hardening, NonFinitePixelsWrittenToPngAreCountedAndSanitised) {
  Image bad = test::make_gradient_image(16, 8, {"R", "G", "B"});
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  bad.plane("R").at(1, 1) = nan;
  bad.plane("G").at(1, 1) = nan;  // one pixel, two channels: counted once
  bad.plane("B").at(5, 2) = nan;
  bad.plane("R").at(7, 3) = inf;
  bad.plane("G").at(9, 4) = -inf;
  test::write_float_exr(bad, dir.file("bad.exr"));
  const std::string graph = dir.file("g.jsonc");
  std::ofstream(graph) << R"({"format": "inkpass-graph", "version": 1, "nodes": {
      "in": {"type": "Read", "params": {"path": "bad.exr"}},
      "out": {"type": "Write", "inputs": {"image": "in.beauty"}, "params": {"path": "out.png", "data": true}}}})";
  auto comp = run_inkpass({"comp", graph});
  EXPECT_EQ(comp.exit_code, 0) << comp.err;
  EXPECT_NE(
      comp.err.find("warning[non-finite-pixels]: node 'out' (Write), frame 1: 4 pixels held NaN "
                    "or infinite values"),
      std::string::npos)
      << comp.err;
  auto convert = run_inkpass({"convert", dir.file("bad.exr"), dir.file("c.png"), "--data"});
  EXPECT_EQ(convert.exit_code, 0) << convert.err;
  EXPECT_NE(convert.err.find("warning[non-finite-pixels]: " + dir.file("bad.exr") + ": 4 pixels"),
            std::string::npos)
      << convert.err;
  for (const std::string& png : {dir.file("out.png"), dir.file("c.png")}) {
    io::ReadOptions raw;
    raw.input_colorspace = "Raw";
    const Image written = io::read_image(png, raw);
    EXPECT_EQ(written.plane("R").at(1, 1), 0.0f) << png;
    EXPECT_EQ(written.plane("B").at(5, 2), 0.0f) << png;
    EXPECT_EQ(written.plane("R").at(7, 3), 1.0f) << png;
    EXPECT_EQ(written.plane("G").at(9, 4), 0.0f) << png;
  }
  // A clean frame says nothing.
  auto clean = run_inkpass({"convert", image, dir.file("clean.png")});
  EXPECT_EQ(clean.err.find("non-finite"), std::string::npos) << clean.err;
}

TEST_F(Hardening, ThreadCountsNoMachineHasAreUsageErrors) {
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"info", image, "--threads", "100000"},
        std::vector<std::string>{"diff", image, image, "--threads", "100000"},
        std::vector<std::string>{"--threads", "-1", "info", image}}) {
    auto r = run_inkpass(args);
    EXPECT_EQ(r.exit_code, args[0] == "diff" ? 64 : 2) << r.err;  // diff's 2 is FAILURE
    EXPECT_NE(r.err.find("--threads"), std::string::npos) << r.err;
  }
}

class RenderOptions : public ::testing::TestWithParam<std::vector<std::string>> {};

TEST_P(RenderOptions, NonFiniteHugeOrMalformedValuesAreRefusedBeforeRendering) {
  test::ScratchDir dir;
  std::vector<std::string> args = {
      "render", std::string(INKPASS_SOURCE_DIR) + "/samples/scenes/still_life.gltf",
      "-o",     dir.file("x.exr"),
      "--size", "16x12"};
  args.insert(args.end(), GetParam().begin(), GetParam().end());
  auto r = run_inkpass(args);
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find(GetParam().front()), std::string::npos) << "names the option: " << r.err;
  EXPECT_TRUE(dir.entries().empty());
}

INSTANTIATE_TEST_SUITE_P(Values, RenderOptions,
                         ::testing::Values(std::vector<std::string>{"--turntable", "nan"},
                                           std::vector<std::string>{"--turntable", "inf"},
                                           std::vector<std::string>{"--turntable", "1e308"},
                                           std::vector<std::string>{"--camera-position", "nan,0,0"},
                                           std::vector<std::string>{"--camera-position",
                                                                    "1e30,0,0"},
                                           std::vector<std::string>{"--camera-lookat", "0,-inf,0"},
                                           std::vector<std::string>{"--ambient", "nan"},
                                           std::vector<std::string>{"--ambient", "inf"},
                                           std::vector<std::string>{"--ambient", "0.1,0.2"},
                                           std::vector<std::string>{"--ambient", "0.1,0.2,0.3,0.4"},
                                           std::vector<std::string>{"--shininess", "nan"},
                                           std::vector<std::string>{"--hull-width-px", "inf"},
                                           std::vector<std::string>{"--embree-isa", "bogus"}));

TEST(RenderScene, CoordinatesBeyondWhatFloatsResolveAreAMalformedScene) {
  test::ScratchDir dir;
  std::ofstream(dir.file("far.obj")) << "v 1e20 0 0\nv 1e20 1 0\nv 1e20 0 1\nvn 1 0 0\n"
                                        "f 1//1 2//1 3//1\n";
  auto r = run_inkpass({"render", dir.file("far.obj"), "-o", dir.file("x.exr"), "--size", "8x8"});
  EXPECT_EQ(r.exit_code, 3) << r.err;
  EXPECT_NE(r.err.find(dir.file("far.obj") + ": error[scene-range]"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir.file("x.exr")));
  // The same triangle at 1e11 renders (no Embree abort on the way).
  std::ofstream(dir.file("near.obj")) << "v 1e11 0 0\nv 1e11 1e10 0\nv 1e11 0 1e10\nvn 1 0 0\n"
                                         "f 1//1 2//1 3//1\n";
  auto ok = run_inkpass({"render", dir.file("near.obj"), "-o", dir.file("y.exr"), "--size", "8x8"});
  EXPECT_EQ(ok.exit_code, 0) << ok.err;
}

TEST(RenderScene, UnknownEmbreeIsaFromTheEnvironmentIsRefused) {
  test::ScratchDir dir;
  ::setenv("INKPASS_EMBREE_ISA", "avx9000", 1);
  auto r =
      run_inkpass({"render", std::string(INKPASS_SOURCE_DIR) + "/samples/scenes/still_life.gltf",
                   "-o", dir.file("x.exr"), "--size", "8x8"});
  ::unsetenv("INKPASS_EMBREE_ISA");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("unknown Embree ISA 'avx9000'"), std::string::npos) << r.err;
}

// The 4-byte little-endian size field of the first attribute of type `type` in an EXR header.
size_t attribute_size_offset(const std::string& bytes, const std::string& type) {
  const size_t at = bytes.find(type + std::string(1, '\0'));
  EXPECT_NE(at, std::string::npos);
  return at + type.size() + 1;
}

TEST_F(Hardening, HeaderAttributeClaimingGigabytesIsRefusedBeforeAllocating) {
  Image with_text = test::make_gradient_image(16, 8, {"R"});
  with_text.metadata()["comment"] = std::string("a note");
  io::write_image(with_text, dir.file("text.exr"));
  std::string bytes = test::read_bytes(dir.file("text.exr"));
  const size_t size_at = attribute_size_offset(bytes, "string");
  const uint32_t huge = 0x7fffffff;
  std::memcpy(&bytes[size_at], &huge, 4);
  test::write_bytes(dir.file("huge.exr"), bytes);
  for (const std::string command : {"info", "convert"}) {
    std::vector<std::string> args = {command, dir.file("huge.exr")};
    if (command == "convert") args.push_back(dir.file("out.png"));
    auto r = run_inkpass(args);
    EXPECT_EQ(r.exit_code, 3) << r.err;
    EXPECT_NE(r.err.find("claims 2147483647 bytes"), std::string::npos) << r.err;
  }
  EXPECT_FALSE(fs::exists(dir.file("out.png")));
}

TEST(FuzzRegressions, ExrAttributeWhoseSizeDisagreesWithItsTypeIsRefused) {
  // Found by fuzz_exr: "chromaticaties" of type chromaticities declaring 116 bytes. OpenEXR
  // reads the 32 the type has, takes the rest for the next attribute, and allocated 1.7 GB
  // for a "string" it found there.
  const std::string file = std::string(INKPASS_SOURCE_DIR) +
                           "/tests/fuzz/regressions/exr/fixed-size-attribute-misdeclared";
  try {
    io::read_header(file);
    FAIL() << "the damaged header was read";
  } catch (const Failure& f) {
    EXPECT_EQ(f.exit_code(), ExitCode::malformed_input);
    EXPECT_NE(
        std::string(f.what()).find(
            "attribute 'chromaticaties' (chromaticities) declares 116 bytes; the type has 32"),
        std::string::npos)
        << f.what();
  }
}

TEST_F(Hardening, HugeDataWindowAroundASmallImageIsMalformedNotOutOfMemory) {
  std::string bytes = test::read_bytes(image);
  // dataWindow (box2i: xmin, ymin, xmax, ymax) widened to 32768x32768 around the 16x8 image:
  // the chunk table no longer matches, and no scratch of 32768^2 pixels may be allocated.
  const size_t at = bytes.find(std::string("dataWindow\0box2i\0", 17));
  ASSERT_NE(at, std::string::npos);
  const int32_t window[4] = {-16376, -16380, 16391, 16387};
  std::memcpy(&bytes[at + 17 + 4], window, sizeof window);
  test::write_bytes(dir.file("wide.exr"), bytes);
  try {
    io::read_image(dir.file("wide.exr"));
    FAIL() << "a damaged file decoded";
  } catch (const Failure& f) {
    EXPECT_EQ(f.exit_code(), ExitCode::malformed_input) << f.what();
  }
}

TEST_F(Hardening, ChannelListOutOfOrderIsRefusedNotReadAsOtherChannels) {
  std::string bytes = test::read_bytes(image);
  // The list is B, G, R; a flipped bit makes G an S, after R: OpenEXR 3.1 would re-sort the
  // names and hand R's pixels to S and S's to R.
  const size_t list = bytes.find(std::string("channels\0chlist\0", 16));
  ASSERT_NE(list, std::string::npos);
  const size_t g = bytes.find(std::string("G\0", 2), list + 16 + 4);
  ASSERT_NE(g, std::string::npos);
  bytes[g] = 'S';
  test::write_bytes(dir.file("flipped.exr"), bytes);
  try {
    io::read_image(dir.file("flipped.exr"));
    FAIL() << "a damaged channel list decoded";
  } catch (const Failure& f) {
    EXPECT_EQ(f.exit_code(), ExitCode::malformed_input);
    EXPECT_NE(std::string(f.what()).find("the channel list is out of order ('S' before 'R')"),
              std::string::npos)
        << f.what();
  }
}

// 30,000 under the sanitizers (92 s at 100,000): their stack frames are several times
// larger, so a recursive walk would overflow there sooner still.
TEST(HugeGraphs, AChainOf100000NodesCompilesWithoutOverflowingTheStack) {
  const int n = test::kUnderSanitizer ? 30000 : 100000;
  std::ostringstream text;
  text << R"({"format": "inkpass-graph", "version": 1, "nodes": {
    "c": {"type": "Constant", "params": {"size": [8, 8]}},)";
  std::string previous = "c";
  for (int i = 0; i < n; ++i) {
    text << "\"g" << i << "\": {\"type\": \"Grade\", \"inputs\": {\"image\": \"" << previous
         << "\"}},\n";
    previous = "g" + std::to_string(i);
  }
  text << R"("out": {"type": "Write", "inputs": {"image": ")" << previous
       << R"("}, "params": {"path": "never.exr"}}}})";
  graph::Graph g;
  std::vector<Diagnostic> diagnostics;
  ASSERT_TRUE(
      graph::load_graph_text(text.str(), "chain.jsonc", nodes::registry(), {}, g, diagnostics))
      << (diagnostics.empty() ? "" : diagnostics.front().format());
  graph::Plan plan;
  ExitCode code = ExitCode::ok;
  ASSERT_TRUE(graph::compile(g, 1, {}, plan, diagnostics, code))
      << (diagnostics.empty() ? "" : diagnostics.front().format());
  EXPECT_EQ(plan.nodes.size(), size_t(n) + 2);

  // Closing the chain into a cycle is found by the same walk, without recursion.
  std::string cyclic = text.str();
  const std::string first_link = "\"g0\": {\"type\": \"Grade\", \"inputs\": {\"image\": \"c\"}}";
  cyclic.replace(cyclic.find(first_link), first_link.size(),
                 "\"g0\": {\"type\": \"Grade\", \"inputs\": {\"image\": \"" + previous + "\"}}");
  diagnostics.clear();
  EXPECT_FALSE(
      graph::load_graph_text(cyclic, "cycle.jsonc", nodes::registry(), {}, g, diagnostics));
  ASSERT_FALSE(diagnostics.empty());
  EXPECT_EQ(diagnostics.back().code, "cycle") << diagnostics.back().format();
}

// --memory-limit (issue 18, load): a graph whose images would not fit is refused before
// any pixel, by validate and by comp, with the figure it would need; the limit takes the
// spellings people use. No test here depends on this machine's memory (the default).
TEST(MemoryLimit, AGraphThatWouldNotFitIsRefusedWithTheFigureItNeeds) {
  test::ScratchDir dir;
  const std::string graph = dir.file("big.jsonc");
  std::ofstream(graph) << R"({"format": "inkpass-graph", "version": 1, "nodes": {
      "c": {"type": "Constant", "params": {"size": [16384, 16384], "color": [0.5, 0.5, 0.5, 1]}},
      "b": {"type": "Blur", "inputs": {"image": "c"}, "params": {"sigma_px": 200}},
      "out": {"type": "Write", "inputs": {"image": "b"}, "params": {"path": "big.####.exr"}}}})";
  auto ok = run_inkpass({"validate", graph, "--memory-limit", "0"});
  EXPECT_EQ(ok.exit_code, 0) << ok.err;
  EXPECT_NE(ok.out.find("images up to 8.0 GiB at once"), std::string::npos) << ok.out;

  // The spellings are ByteSize.*'s; here, the message with the limit as it was read.
  auto refused = run_inkpass({"validate", graph, "--memory-limit", "4.5GiB"});
  EXPECT_EQ(refused.exit_code, 2) << refused.err;
  EXPECT_NE(refused.err.find("big.jsonc: error[memory-limit]: frame 1 holds up to 8.0 GiB of "
                             "images at once (the outputs of 'c' 4.0 GiB, 'b' 4.0 GiB): over "
                             "the memory limit of 4.5 GiB"),
            std::string::npos)
      << refused.err;
  // comp refuses before computing or writing anything; two frames at once need twice.
  auto comp = run_inkpass(
      {"comp", graph, "--memory-limit", "12G", "--frames", "1-2", "--parallel-frames", "2"});
  EXPECT_EQ(comp.exit_code, 2) << comp.err;
  EXPECT_NE(comp.err.find("16.0 GiB for 2 frames at once"), std::string::npos) << comp.err;
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 1);

  auto bad = run_inkpass({"validate", graph, "--memory-limit", "6X"});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("error[memory-limit-syntax]: --memory-limit 6X is not a size"),
            std::string::npos)
      << bad.err;
}

// A batch overlaps its frames' reads, kernels and writes only when that fits the memory
// limit: here a frame needs 32 MiB (the Constant and its Blur), overlapped frames 64 MiB
// (the next frame's Constant and the last one's Blur beside them), and a limit between the
// two runs the frames' stages in turn, says so, and writes the same files.
TEST(MemoryLimit, ABatchThatWouldNotFitOverlappedRunsItsStagesInTurn) {
  test::ScratchDir dir;
  const std::string graph = dir.file("g.jsonc");
  std::ofstream(graph) << R"({"format": "inkpass-graph", "version": 1, "nodes": {
      "c": {"type": "Constant", "params": {"size": [1024, 1024], "color": [0.5, 0.25, 0.125, 1]}},
      "b": {"type": "Blur", "inputs": {"image": "c"}, "params": {"sigma_px": 1}},
      "out": {"type": "Write", "inputs": {"image": "b"}, "params": {"path": "o.####.exr", "compression": "none"}}}})";
  auto overlapped = run_inkpass({"comp", graph, "--frames", "1-3"});
  ASSERT_EQ(overlapped.exit_code, 0) << overlapped.err;
  EXPECT_EQ(overlapped.err.find("pipeline-off"), std::string::npos) << overlapped.err;
  const std::string first = test::read_bytes(dir.file("o.0001.exr"));
  for (int f : {1, 2, 3}) fs::remove(dir.file("o.000" + std::to_string(f) + ".exr"));

  auto in_turn = run_inkpass({"comp", graph, "--frames", "1-3", "--memory-limit", "48M"});
  ASSERT_EQ(in_turn.exit_code, 0) << in_turn.err;
  EXPECT_NE(in_turn.err.find("g.jsonc: info[pipeline-off]: frames run one stage at a time: "
                             "overlapping reads, kernels and writes would hold up to 64 MiB, "
                             "over the memory limit of 48 MiB"),
            std::string::npos)
      << in_turn.err;
  for (int f : {1, 2, 3})
    EXPECT_EQ(test::read_bytes(dir.file("o.000" + std::to_string(f) + ".exr")), first) << f;
}

TEST(Diagnostics, ControlCharactersAreShownAsEscapes) {
  const Diagnostic d{Severity::error,
                     "link-bad",
                     "no input 'b\x1f' (\x1b[31mred\x1b[0m)",
                     {"g\x07.jsonc", 3, 4},
                     "did you mean 'b'?\n"};
  EXPECT_EQ(d.format(),
            "g\\u0007.jsonc:3:4: error[link-bad]: no input 'b\\u001f' (\\u001b[31mred\\u001b[0m)\n"
            "  hint: did you mean 'b'?\\u000a");
}

}  // namespace
}  // namespace inkpass
