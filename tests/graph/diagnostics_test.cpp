// One small bad graph per diagnostic code, with the exact message a user sees
// (design.md, graph files: "file:line:col: error[code]: message", with a did-you-mean hint).

#include <gtest/gtest.h>

#include "graph/engine.h"
#include "graph/graph.h"
#include "io/image_io.h"
#include "nodes/all_nodes.h"
#include "support/test_support.h"

namespace inkpass::graph {
namespace {

class GraphDiagnostics : public ::testing::Test {
 protected:
  test::ScratchDir dir;

  void SetUp() override {
    io::write_image(test::make_gradient_image(8, 4, {"R", "G", "B", "A", "Z", "N.X", "N.Y", "N.Z"}),
                    dir.file("aov.exr"));
    io::write_image(test::make_gradient_image(4, 4, {"R", "G", "B", "A"}), dir.file("small.exr"));
  }

  // Every diagnostic of loading `body` (the "nodes" object), and of compiling frame 1 when
  // loading succeeded; the graph file is g.jsonc in the scratch folder.
  std::vector<std::string> diagnose(
      const std::string& nodes, const std::vector<std::string>& sets = {},
      const std::string& header = R"("format": "inkpass-graph", "version": 1)") {
    return diagnose_text("{" + header + ",\n\"nodes\": " + nodes + "}", sets);
  }

  std::vector<int> frames = {1};  // the run's frames, for compile

  std::vector<std::string> diagnose_text(const std::string& text,
                                         const std::vector<std::string>& sets = {}) {
    std::vector<ParamOverride> overrides;
    for (const auto& s : sets) overrides.push_back(parse_param_override(s));
    Graph graph;
    std::vector<Diagnostic> diagnostics;
    if (load_graph_text(text, file(), nodes::registry(), overrides, graph, diagnostics)) {
      Plan plan;
      ExitCode code;
      compile(graph, 1, CompileOptions{true, frames, "error"}, plan, diagnostics, code);
    }
    std::vector<std::string> out;
    for (const auto& d : diagnostics) out.push_back(d.format());
    return out;
  }

  std::string file() const { return dir.file("g.jsonc"); }
  std::string at(int line, int column) const {
    return file() + ":" + std::to_string(line) + ":" + std::to_string(column) + ": ";
  }
};

using Lines = std::vector<std::string>;

// Each expected line compared on its own, so a failure shows the one that differs.
void expect_diagnostics(const Lines& actual, const Lines& expected, int line) {
  SCOPED_TRACE("test line " + std::to_string(line));
  EXPECT_EQ(actual.size(), expected.size());
  for (size_t i = 0; i < std::min(actual.size(), expected.size()); ++i)
    EXPECT_EQ(actual[i], expected[i]);
  for (size_t i = expected.size(); i < actual.size(); ++i)
    ADD_FAILURE() << "unexpected: " << actual[i];
}
#define EXPECT_DIAGNOSTICS(...) expect_diagnostics(__VA_ARGS__, __LINE__)

const char* kWrite =
    R"("out": {"type": "Write", "inputs": {"image": "r"}, "params": {"path": "o.####.exr"}})";

TEST_F(GraphDiagnostics, ValidGraphHasNone) {
  EXPECT_DIAGNOSTICS(diagnose(std::string(R"({"r": {"type": "Read", "params": {"path": "aov.exr"}},
)") + kWrite + "}"),
                     Lines{});
}

TEST_F(GraphDiagnostics, Syntax) {
  EXPECT_DIAGNOSTICS(
      diagnose_text("{\"format\": \"inkpass-graph\",, }"),
      Lines{at(1, 28) + "error[syntax]: expected a member name in double quotes, found ','"});
}

TEST_F(GraphDiagnostics, DuplicateKey) {
  EXPECT_DIAGNOSTICS(
      diagnose(std::string("{\"r\": {\"type\": \"Read\", \"params\": {\"path\": \"aov.exr\", "
                           "\"path\": \"b.exr\"}},\n") +
               kWrite + "}"),
      Lines{at(2, 63) +
            "error[duplicate-key]: duplicate key \"path\" (first at line 2); JSON readers would "
            "silently keep only one of them\n  hint: remove or rename one of the two"});
}

TEST_F(GraphDiagnostics, FormatAndVersion) {
  EXPECT_DIAGNOSTICS(
      diagnose_text("{\"nodes\": {}}"),
      Lines{at(1, 1) +
            "error[format]: missing \"format\": \"inkpass-graph\"\n  hint: an inkpass graph "
            "starts with { \"format\": \"inkpass-graph\", \"version\": 1, ..."});
  EXPECT_DIAGNOSTICS(
      diagnose("{}", {}, R"("format": "inkpass-graph", "version": 2)"),
      Lines{at(1, 40) +
            "error[version-newer]: graph version 2 is newer than this inkpass reads (1)\n"
            "  hint: upgrade inkpass to run this graph"});
  EXPECT_DIAGNOSTICS(
      diagnose("{}", {}, R"("format": "inkpass-graph", "version": 0)"),
      Lines{at(1, 40) + "error[version]: graph version 0 does not exist (the first is 1)"});
  EXPECT_DIAGNOSTICS(
      diagnose("{}", {}, R"("format": "inkpass-graph", "version": 1, "frame": "1-3")"),
      Lines{at(1, 43) +
                "error[key-unknown]: the graph has no key 'frame' (allowed: format, version, "
                "frames, nodes, description)\n  hint: did you mean 'frames'?",
            at(2, 10) +
                "error[no-output]: the graph has no output node, so it would compute nothing\n"
                "  hint: add a Write node"});
}

TEST_F(GraphDiagnostics, UnknownNodeType) {
  EXPECT_DIAGNOSTICS(
      diagnose(std::string(R"({"r": {"type": "Raed", "params": {"path": "aov.exr"}}, )") + kWrite +
               "}"),
      Lines{at(2, 25) + "error[node-type-unknown]: node 'r' has unknown type 'Raed'\n"
                        "  hint: did you mean 'Read'?",
            at(2, 110) +
                "error[link-bad]: node 'out' (Write): input 'image' links to 'r', but there "
                "is no node 'r'"});
}

TEST_F(GraphDiagnostics, NodeId) {
  EXPECT_DIAGNOSTICS(
      diagnose(std::string(R"({"r.x": {"type": "Read"}, )") + kWrite + "}"),
      Lines{at(2, 11) +
                "error[node-id]: node id 'r.x' must start with a letter or '_' and hold only "
                "letters, digits, '_' and '-'\n  hint: '.' separates a node from its port in links",
            at(2, 81) +
                "error[link-bad]: node 'out' (Write): input 'image' links to 'r', but there "
                "is no node 'r'"});
}

TEST_F(GraphDiagnostics, ParamUnknownWithSuggestion) {
  EXPECT_DIAGNOSTICS(
      diagnose(std::string(R"({"r": {"type": "Read", "params": {"path": "aov.exr"}},
"b": {"type": "Blur", "inputs": {"image": "r"}, "params": {"sigma": 2}},
"out": {"type": "Write", "inputs": {"image": "b"}, "params": {"path": "o.exr"}}})")),
      Lines{at(3, 60) + "error[param-unknown]: node 'b' (Blur) has no parameter 'sigma'\n"
                        "  hint: did you mean 'sigma_px'?"});
}

TEST_F(GraphDiagnostics, ParamTypeRangeEnumMissing) {
  EXPECT_DIAGNOSTICS(
      diagnose(R"({"r": {"type": "Read"},
"d": {"type": "Dilate", "inputs": {"image": "r"}, "params": {"radius_px": 1.5}},
"b": {"type": "Blur", "inputs": {"image": "d"}, "params": {"sigma_px": -1}},
"out": {"type": "Write", "inputs": {"image": "b"}, "params": {"path": "o.exr", "compression": "zipp"}}})"),
      Lines{
          at(2, 11) +
              "error[param-missing]: node 'r' (Read): required parameter 'path' is not set\n"
              "  hint: The file; relative to the graph file, frame tokens (####, @, %04d) allowed.",
          at(3, 75) + "error[param-type]: node 'd' (Dilate): parameter 'radius_px': expected an "
                      "integer, got a number",
          at(4, 72) +
              "error[param-range]: node 'b' (Blur): parameter 'sigma_px': the value must be in "
              "[0, 200], got -1",
          at(5, 95) +
              "error[param-enum]: node 'out' (Write): parameter 'compression': must be one of "
              "zip, zips, piz, rle, none, dwaa; got 'zipp'\n  hint: did you mean 'zip'?"});
}

// A Write's bits are in [8, 16] as a parameter, and only 8 or 16 make a file.
TEST_F(GraphDiagnostics, WriteBitsOtherThan8Or16) {
  EXPECT_DIAGNOSTICS(
      diagnose(R"({"c": {"type": "Constant", "params": {"size": [4, 4]}},
"out": {"type": "Write", "inputs": {"image": "c"}, "params": {"path": "o.png", "bits": 12}}})"),
      Lines{at(3, 88) + "error[param-range]: node 'out' (Write): 'bits' must be 8 or 16, got 12"});
}

TEST_F(GraphDiagnostics, InputUnknownAndMissing) {
  EXPECT_DIAGNOSTICS(
      diagnose(R"({"r": {"type": "Read", "params": {"path": "aov.exr"}},
"m": {"type": "Multiply", "inputs": {"a": "r", "c": "r"}},
"out": {"type": "Write", "inputs": {"image": "m"}, "params": {"path": "o.exr"}}})"),
      Lines{at(3, 48) + "error[input-unknown]: node 'm' (Multiply) has no input 'c'\n  hint: did "
                        "you mean 'a'?",
            at(3, 1) +
                "error[input-missing]: node 'm' (Multiply): required input 'b' is not linked\n"
                "  hint: add \"inputs\": { \"b\": \"<node>.<port>\" }"});
}

TEST_F(GraphDiagnostics, LinkToUnknownPort) {
  EXPECT_DIAGNOSTICS(
      diagnose(R"({"r": {"type": "Read", "params": {"path": "aov.exr"}},
"out": {"type": "Write", "inputs": {"image": "r.normals"}, "params": {"path": "o.exr"}}})"),
      Lines{at(3, 46) +
            "error[link-bad]: node 'out' (Write): input 'image' links to 'r.normals', but "
            "Read has no output 'normals'\n  hint: did you mean 'normal'?"});
}

TEST_F(GraphDiagnostics, CyclePrintsThePath) {
  EXPECT_DIAGNOSTICS(diagnose(R"({"a": {"type": "Blur", "inputs": {"image": "c"}},
"b": {"type": "Grade", "inputs": {"image": "a"}},
"c": {"type": "Dilate", "inputs": {"image": "b"}},
"out": {"type": "Write", "inputs": {"image": "c"}, "params": {"path": "o.exr"}}})"),
                     Lines{at(2, 11) + "error[cycle]: the graph has a cycle: a -> b -> c -> a\n"
                                       "  hint: a node cannot depend on its own output"});
}

TEST_F(GraphDiagnostics, NoOutput) {
  EXPECT_DIAGNOSTICS(
      diagnose(R"({"r": {"type": "Read", "params": {"path": "aov.exr"}}})"),
      Lines{at(2, 10) +
            "error[no-output]: the graph has no output node, so it would compute nothing\n"
            "  hint: add a Write node"});
}

TEST_F(GraphDiagnostics, SetOverrides) {
  std::string graph =
      std::string(R"({"r": {"type": "Read", "params": {"path": "aov.exr"}}, )") + kWrite + "}";
  EXPECT_DIAGNOSTICS(
      diagnose(graph, {"outt.compression=none"}),
      Lines{"--set outt.compression=none: error[set-node-unknown]: the graph has no node 'outt'\n"
            "  hint: did you mean 'out'?"});
  EXPECT_DIAGNOSTICS(diagnose(graph, {"out.compression=lzw"}),
                     Lines{"--set out.compression=lzw: error[param-enum]: node 'out' (Write): "
                           "parameter 'compression': "
                           "must be one of zip, zips, piz, rle, none, dwaa; got 'lzw'"});
  EXPECT_DIAGNOSTICS(diagnose(graph, {"out.compression=\"none\""}), Lines{});
  try {
    parse_param_override("outcompression");
    FAIL() << "expected a Failure";
  } catch (const Failure& f) {
    EXPECT_EQ(f.diagnostic().format(),
              "error[set-syntax]: --set 'outcompression' is not node.param=value\n"
              "  hint: for example --set ink.width_px=3");
  }
}

TEST_F(GraphDiagnostics, ChannelMismatch) {
  EXPECT_DIAGNOSTICS(
      diagnose(R"({"r": {"type": "Read", "params": {"path": "aov.exr"}},
"s": {"type": "Mix", "inputs": {"a": "r", "b": "r", "mask": "r.normal"}},
"out": {"type": "Write", "inputs": {"image": "s"}, "params": {"path": "o.####.exr"}}})"),
      Lines{at(3, 61) +
            "error[channel-mismatch]: node 's' (Mix): input 'mask' needs 1 channels, but "
            "'r.normal' gives 3 (X,Y,Z)\n  hint: link a port with 1 channels, or Shuffle first"});
}

TEST_F(GraphDiagnostics, ChannelMissing) {
  EXPECT_DIAGNOSTICS(
      diagnose(R"({"r": {"type": "Read", "params": {"path": "aov.exr"}},
"o": {"type": "Over", "inputs": {"fg": "r.depth", "bg": "r"}},
"out": {"type": "Write", "inputs": {"image": "o"}, "params": {"path": "o.####.exr"}}})"),
      Lines{at(3, 40) + "error[channel-missing]: node 'o' (Over): input 'fg' needs channel A, but "
                        "'r.depth' gives Z\n  hint: add it with a Shuffle node"});
  // A Read port whose channels the file lacks.
  EXPECT_DIAGNOSTICS(
      diagnose(R"({"r": {"type": "Read", "params": {"path": "aov.exr"}},
"out": {"type": "Write", "inputs": {"image": "r.uv"}, "params": {"path": "o.####.exr"}}})"),
      Lines{at(2, 52) + "error[channel-missing]: node 'r' (Read): output 'uv' is linked, but " +
            dir.file("aov.exr") +
            " has no UV.U, UV.V\n  hint: name the file's channels with \"channel_map\": { "
            "\"uv\": \"<layer>\" } or { \"uv.U\": \"<file channel>\" }"});
}

TEST_F(GraphDiagnostics, ResolutionMismatch) {
  EXPECT_DIAGNOSTICS(
      diagnose(R"({"r": {"type": "Read", "params": {"path": "aov.exr"}},
"s": {"type": "Read", "params": {"path": "small.exr"}},
"m": {"type": "Multiply", "inputs": {"a": "r", "b": "s"}},
"out": {"type": "Write", "inputs": {"image": "m"}, "params": {"path": "o.####.exr"}}})"),
      Lines{at(4, 53) +
            "error[resolution-mismatch]: node 'm' (Multiply): input 'b' ('s') is 4x4, but "
            "input 'a' ('r') is 8x4\n  hint: inputs of one node must have the same size"});
}

TEST_F(GraphDiagnostics, WriteOverInput) {
  EXPECT_DIAGNOSTICS(
      diagnose(R"({"r": {"type": "Read", "params": {"path": "aov.exr"}},
"out": {"type": "Write", "inputs": {"image": "r"}, "params": {"path": "./aov.exr"}}})"),
      Lines{at(3, 71) + "error[write-over-input]: node 'out' (Write) would write '" +
            dir.file("aov.exr") + "', which node 'r' (Read) reads\n  hint: write to another file"});
}

TEST_F(GraphDiagnostics, FileMissing) {
  EXPECT_DIAGNOSTICS(
      diagnose(R"({"r": {"type": "Read", "params": {"path": "shot.####.exr"}},
"out": {"type": "Write", "inputs": {"image": "r"}, "params": {"path": "o.exr"}}})"),
      Lines{at(2, 52) +
            "error[file-missing]: node 'r' (Read): frame 1: " + dir.file("shot.0001.exr") +
            " does not exist\n  hint: --missing-frame black|hold renders it from other frames"});
}

TEST_F(GraphDiagnostics, PathFrameToken) {
  frames = {1, 2};
  EXPECT_DIAGNOSTICS(
      diagnose(R"({"r": {"type": "Read", "params": {"path": "aov.exr"}},
"out": {"type": "Write", "inputs": {"image": "r"}, "params": {"path": "o.exr"}}})"),
      Lines{at(3, 71) +
            "error[path-frame-token]: node 'out' (Write): the run has 2 frames but 'path' "
            "has no frame token, so each frame would overwrite the last\n"
            "  hint: put #### in the file name"});
}

TEST_F(GraphDiagnostics, UnusedNodeIsAWarning) {
  EXPECT_DIAGNOSTICS(
      diagnose(std::string(R"({"r": {"type": "Read", "params": {"path": "aov.exr"}},
"lost": {"type": "Blur", "inputs": {"image": "r"}}, )") +
               kWrite + "}"),
      Lines{at(3, 1) +
            "warning[node-unused]: node 'lost' (Blur) feeds no output node and will not run"});
}

}  // namespace
}  // namespace inkpass::graph
