// Determinism through the command line (issue 18): a graph with every node type gives the
// same bytes for --threads 1, 2 and 0, for --parallel-frames 1 and 2, and from run to run.
// The graph is checked against the registry, so a node added later without joining it fails
// here instead of going untested.

#include <gtest/gtest.h>

#include <fstream>
#include <set>

#include "nodes/all_nodes.h"
#include "support/test_support.h"

namespace inkpass {
namespace {

// Every node type on the 128x96 AOV render; four frames of the same file, so
// --parallel-frames 2 runs two at once.
const char* kEveryNode =
    R"graph({"format": "inkpass-graph", "version": 1, "frames": "1-4", "nodes": {
  "r":     {"type": "Read", "params": {"path": "AOVS"}},
  "cel":   {"type": "CelShade", "inputs": {"image": "r.beauty"}, "params": {"shades_l": 4}},
  "hatch": {"type": "Hatch", "inputs": {"light": "r.light", "uv": "r.uv", "uvd": "r.uvd"},
            "params": {"space": "uv"}},
  "ink":   {"type": "Outline", "inputs": {"depth": "r.depth", "normal": "r.normal", "hull": "r.hull"}},
  "grade": {"type": "Grade", "inputs": {"image": "cel"}, "params": {"gain": 1.2, "gamma": 1.3}},
  "cs":    {"type": "ColorSpace", "inputs": {"image": "grade"},
            "params": {"to": "sRGB Encoded Rec.709 (sRGB)"}},
  "blur":  {"type": "Blur", "inputs": {"image": "cs"}, "params": {"sigma_px": 1.5}},
  "dil":   {"type": "Dilate", "inputs": {"image": "r.hull"}, "params": {"radius_px": 2}},
  "ero":   {"type": "Erode", "inputs": {"image": "dil"}, "params": {"radius_px": 1}},
  "shuf":  {"type": "Shuffle", "inputs": {"image": "r.beauty", "b": "ero"},
            "params": {"map": {"R": "G", "G": "B", "B": "R", "A": "b.A"}}},
  "paper": {"type": "Constant", "params": {"color": [0.9, 0.85, 0.7, 1]}},
  "mul":   {"type": "Multiply", "inputs": {"a": "blur", "b": "hatch"}},
  "add":   {"type": "Add", "inputs": {"a": "mul", "b": "paper"}},
  "scr":   {"type": "Screen", "inputs": {"a": "add", "b": "shuf"}},
  "mix":   {"type": "Mix", "inputs": {"a": "scr", "b": "cel"}, "params": {"mix": 0.3}},
  "over":  {"type": "Over", "inputs": {"fg": "ink", "bg": "mix"}},
  "exr":   {"type": "Write", "inputs": {"image": "over"}, "params": {"path": "out/c.####.exr", "type": "float"}},
  "png":   {"type": "Write", "inputs": {"image": "over"}, "params": {"path": "out/c.####.png"}}}})graph";

TEST(Determinism, EveryNodeTypeGivesTheSameBytesForAnyThreadsAndParallelFrames) {
  std::string graph = kEveryNode;
  const std::string aovs =
      std::string(INKPASS_SOURCE_DIR) + "/tests/data/comp/still_life_128x96.exr";
  graph.replace(graph.find("AOVS"), 4, aovs);

  std::set<std::string> missing;
  for (const auto* spec : nodes::registry().specs())
    if (graph.find("\"type\": \"" + spec->type + "\"") == std::string::npos)
      missing.insert(spec->type);
  EXPECT_TRUE(missing.empty()) << "node types the graph lacks: "
                               << ::testing::PrintToString(missing);

  test::ScratchDir dir;
  std::ofstream(dir.file("every.jsonc")) << graph;
  auto outputs = [&](const std::vector<std::string>& options) {
    std::filesystem::remove_all(dir.path() / "out");
    std::vector<std::string> args = {"comp", dir.file("every.jsonc")};
    args.insert(args.end(), options.begin(), options.end());
    auto r = test::run_inkpass(args);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    std::vector<std::string> bytes;
    for (int f = 1; f <= 4; ++f)
      for (const char* ext : {"exr", "png"})
        bytes.push_back(test::read_bytes(dir.file("out/c.000" + std::to_string(f) + "." + ext)));
    return bytes;
  };
  // The reference generates its TAMs in one thread (the suite's INKPASS_TAM_CACHE=off); the
  // first variant generates them in two, with two frames at once, into a cache the later
  // variants load from: a TAM made in any thread count, or loaded, gives the same bytes.
  // (The cache also keeps this test fast: generating is most of each run, 23 s under ASan.)
  const auto reference = outputs({"--threads", "1"});
  ASSERT_FALSE(reference.front().empty());
  EXPECT_NE(reference[0], test::read_bytes(aovs)) << "the graph did something";
  const std::string cache = dir.file("tam-cache");
  for (const auto& options : std::vector<std::vector<std::string>>{
           {"--threads", "2", "--parallel-frames", "2", "--tam-cache", cache},
           {"--threads", "2", "--tam-cache", cache},
           {"--threads", "0", "--tam-cache", cache},
           {"--threads", "1", "--parallel-frames", "2", "--tam-cache", cache},
           {"--threads", "1", "--tam-cache", cache}}) {
    const auto again = outputs(options);
    for (size_t i = 0; i < reference.size(); ++i)
      EXPECT_TRUE(again[i] == reference[i])
          << ::testing::PrintToString(options) << ": output " << i << " differs";
  }
  EXPECT_FALSE(std::filesystem::is_empty(cache)) << "the first variant stored its TAMs";
}

}  // namespace
}  // namespace inkpass
