// The engine: hash-then-compute caching (what a re-run recomputes), fusion and thread counts
// that change nothing in the output, plan structure.

#include "graph/engine.h"

#include <gtest/gtest.h>

#include "core/parallel.h"
#include "io/image_io.h"
#include "nodes/all_nodes.h"
#include "nodes/node_test_support.h"
#include "support/test_support.h"

namespace inkpass::graph {
namespace {

io::WriteOptions with_type(io::PixelType type) {
  io::WriteOptions options;
  options.default_type = type;
  return options;
}

// Same channels, same bits (tests/nodes/node_test_support.h).
void expect_identical(const Image& a, const Image& b) {
  EXPECT_EQ(test::first_bit_difference(a, b), "");
}

class Engine : public ::testing::Test {
 protected:
  test::ScratchDir dir;

  void SetUp() override {
    io::write_image(test::make_gradient_image(61, 37, {"R", "G", "B", "A", "Z", "hull.A"}),
                    dir.file("aov.exr"), with_type(io::PixelType::float32));
  }

  // Two outputs: a colour chain with a fused Grade -> Multiply, and a dilated hull mask.
  std::string graph_text() const {
    return R"({"format": "inkpass-graph", "version": 1, "nodes": {
      "r": {"type": "Read", "params": {"path": "aov.exr"}},
      "blur": {"type": "Blur", "inputs": {"image": "r"}, "params": {"sigma_px": 1.5}},
      "grade": {"type": "Grade", "inputs": {"image": "blur"}, "params": {"gamma": 1.3}},
      "paper": {"type": "Constant", "params": {"color": [0.9, 0.8, 0.7, 1]}},
      "tint": {"type": "Multiply", "inputs": {"a": "grade", "b": "paper"}},
      "hull": {"type": "Dilate", "inputs": {"image": "r.hull"}, "params": {"radius_px": 2}},
      "ink": {"type": "Shuffle", "inputs": {"image": "hull"}, "params": {"map": {"R": 0, "G": 0, "B": 0, "A": "A"}}},
      "comp": {"type": "Over", "inputs": {"fg": "ink", "bg": "tint"}},
      "out": {"type": "Write", "inputs": {"image": "comp"}, "params": {"path": "comp.exr", "type": "float", "compression": "none"}},
      "mask": {"type": "Write", "inputs": {"image": "hull"}, "params": {"path": "mask.exr", "type": "float"}}
    }})";
  }

  Graph load(const std::vector<std::string>& sets = {}) {
    std::vector<ParamOverride> overrides;
    for (const auto& s : sets) overrides.push_back(parse_param_override(s));
    Graph graph;
    std::vector<Diagnostic> diagnostics;
    EXPECT_TRUE(load_graph_text(graph_text(), dir.file("g.jsonc"), nodes::registry(), overrides,
                                graph, diagnostics));
    return graph;
  }

  Plan compile_ok(const Graph& graph, CompileOptions options = {}) {
    Plan plan;
    std::vector<Diagnostic> diagnostics;
    ExitCode code;
    EXPECT_TRUE(compile(graph, 1, options, plan, diagnostics, code));
    EXPECT_TRUE(diagnostics.empty()) << diagnostics.front().format();
    return plan;
  }

  std::map<std::string, int> executions(const RunStats& stats) {
    std::map<std::string, int> out;
    for (const auto& n : stats.nodes) out[n.id] = n.executions;
    return out;
  }
};

TEST_F(Engine, FusesSingleReaderPixelChains) {
  Graph graph = load();
  Plan plan = compile_ok(graph);
  std::vector<std::vector<std::string>> steps;
  for (const auto& step : plan.steps) {
    steps.emplace_back();
    for (int p : step.nodes) steps.back().push_back(plan.nodes[size_t(p)].source->id);
  }
  // grade -> tint -> comp and ink -> comp are single-reader pixel links; hull has two
  // readers (ink and mask), so it is materialised.
  using Steps = std::vector<std::vector<std::string>>;
  EXPECT_EQ(steps, (Steps{{"r"},
                          {"hull"},
                          {"blur"},
                          {"paper"},
                          {"ink", "grade", "tint", "comp"},
                          {"out"},
                          {"mask"}}));
  EXPECT_EQ(plan.width, 61);
  EXPECT_EQ(plan.height, 37);
}

// A pixel node read twice, by both inputs of one reader or by two readers, is materialised:
// fused into a reader's row pass, its rows would be there for one read only. Fusing the
// first case passed every test but a CLI determinism run (mutate.sh's m23).
TEST_F(Engine, APixelNodeReadTwiceIsNotFused) {
  const std::string text = R"({"format": "inkpass-graph", "version": 1, "nodes": {
    "r": {"type": "Read", "params": {"path": "aov.exr"}},
    "grade": {"type": "Grade", "inputs": {"image": "r"}, "params": {"gamma": 1.3}},
    "square": {"type": "Multiply", "inputs": {"a": "grade", "b": "grade"}},
    "half": {"type": "Grade", "inputs": {"image": "square"}, "params": {"gain": 0.5}},
    "sum": {"type": "Add", "inputs": {"a": "half", "b": "square"}},
    "out": {"type": "Write", "inputs": {"image": "sum"}, "params": {"path": "twice.exr", "type": "float", "compression": "none"}}
  }})";
  Graph graph;
  std::vector<Diagnostic> diagnostics;
  ASSERT_TRUE(
      load_graph_text(text, dir.file("twice.jsonc"), nodes::registry(), {}, graph, diagnostics));
  const Plan plan = compile_ok(graph);
  std::map<std::string, int> step_of;
  for (size_t s = 0; s < plan.steps.size(); ++s)
    for (int p : plan.steps[s].nodes) step_of[plan.nodes[size_t(p)].source->id] = int(s);
  EXPECT_NE(step_of["grade"], step_of["square"]) << "grade is read twice by square";
  EXPECT_NE(step_of["square"], step_of["half"]) << "square is read by half and by sum";
  EXPECT_NE(step_of["square"], step_of["sum"]) << "square is read by half and by sum";
  EXPECT_EQ(step_of["half"], step_of["sum"]) << "half has one reader, a pixel node";

  Cache cache;
  RunStats stats;
  execute(plan, cache, stats);
  const Image fused = io::read_image(dir.file("twice.exr"));
  CompileOptions unfused;
  unfused.fuse = false;
  Cache cache_unfused;
  execute(compile_ok(graph, unfused), cache_unfused, stats);
  expect_identical(fused, io::read_image(dir.file("twice.exr")));
}

TEST_F(Engine, RerunAfterOneParamChangeRecomputesOnlyWhatDependsOnIt) {
  Cache cache;
  {
    Graph graph = load();
    RunStats stats;
    execute(compile_ok(graph), cache, stats);
    for (const auto& [id, runs] : executions(stats)) EXPECT_EQ(runs, 1) << id;
  }
  {
    Graph graph = load({"grade.gamma=1.6"});
    RunStats stats;
    execute(compile_ok(graph), cache, stats);
    // The fused step holding grade runs again, and so do the outputs; the Read, the Blur, the
    // Constant and the Dilate come from the cache.
    EXPECT_EQ(executions(stats), (std::map<std::string, int>{{"r", 0},
                                                             {"blur", 0},
                                                             {"grade", 1},
                                                             {"paper", 0},
                                                             {"tint", 1},
                                                             {"hull", 0},
                                                             {"ink", 1},
                                                             {"comp", 1},
                                                             {"out", 1},
                                                             {"mask", 1}}));
  }
  {
    Graph graph = load({"grade.gamma=1.6"});
    RunStats stats;
    execute(compile_ok(graph), cache, stats);
    // Nothing changed: only the sinks run (they always write).
    EXPECT_EQ(executions(stats)["comp"], 0);
    EXPECT_EQ(executions(stats)["out"], 1);
    EXPECT_EQ(executions(stats)["r"], 0);
  }
}

TEST_F(Engine, ChangedInputFileIsReadAgain) {
  Cache cache;
  RunStats first, second;
  execute(compile_ok(load()), cache, first);
  // A new file under the same name (different size, so the key changes even within the
  // file system's timestamp resolution).
  io::write_image(test::make_gradient_image(61, 37, {"R", "G", "B", "A", "Z", "hull.A"}),
                  dir.file("aov.exr"), with_type(io::PixelType::half));
  execute(compile_ok(load()), cache, second);
  EXPECT_EQ(executions(second)["r"], 1);
  EXPECT_EQ(executions(second)["blur"], 1);
  EXPECT_EQ(executions(second)["paper"], 0);
}

// A pipelined batch runs a frame in three phases on different threads (inkpass comp): the
// reads, then the kernels, then the writes. Together they do what execute() does, step for
// step, and nothing of a later phase runs early.
TEST_F(Engine, FramePhasesDoWhatExecuteDoes) {
  Graph graph = load();
  const Plan plan = compile_ok(graph);
  Cache whole_cache;
  RunStats whole;
  execute(plan, whole_cache, whole);
  const Image written = io::read_image(dir.file("comp.exr"));
  std::filesystem::remove(dir.file("comp.exr"));
  std::filesystem::remove(dir.file("mask.exr"));

  const Plan again = compile_ok(graph);
  Cache cache;
  RunStats phased;
  FrameExecution frame(again, cache, phased);
  frame.run(FrameExecution::Phase::sources);
  EXPECT_EQ(executions(phased), (std::map<std::string, int>{{"r", 1},
                                                            {"blur", 0},
                                                            {"grade", 0},
                                                            {"paper", 1},
                                                            {"tint", 0},
                                                            {"hull", 0},
                                                            {"ink", 0},
                                                            {"comp", 0},
                                                            {"out", 0},
                                                            {"mask", 0}}));
  EXPECT_THROW(frame.run(FrameExecution::Phase::sinks), std::logic_error);
  frame.run(FrameExecution::Phase::compute);
  EXPECT_EQ(executions(phased)["comp"], 1);
  EXPECT_EQ(executions(phased)["out"], 0);
  EXPECT_FALSE(std::filesystem::exists(dir.file("comp.exr")));
  frame.run(FrameExecution::Phase::sinks);
  EXPECT_EQ(executions(phased), executions(whole));
  expect_identical(io::read_image(dir.file("comp.exr")), written);
  EXPECT_THROW(frame.run(FrameExecution::Phase::sources), std::logic_error);
}

TEST_F(Engine, FusedAndUnfusedGiveIdenticalOutput) {
  Graph graph = load();
  Cache cache_fused, cache_unfused;
  RunStats stats;
  execute(compile_ok(graph), cache_fused, stats);
  Image fused = io::read_image(dir.file("comp.exr"));
  CompileOptions unfused_options;
  unfused_options.fuse = false;
  Plan unfused = compile_ok(graph, unfused_options);
  EXPECT_EQ(unfused.steps.size(), unfused.nodes.size());
  execute(unfused, cache_unfused, stats);
  expect_identical(fused, io::read_image(dir.file("comp.exr")));
}

TEST_F(Engine, OneAndTwoThreadsGiveIdenticalOutput) {
  Graph graph = load();
  set_thread_count(1);
  Cache one, two;
  RunStats stats;
  execute(compile_ok(graph), one, stats);
  Image single = io::read_image(dir.file("comp.exr"));
  Image single_mask = io::read_image(dir.file("mask.exr"));
  set_thread_count(2);
  execute(compile_ok(graph), two, stats);
  set_thread_count(0);
  expect_identical(single, io::read_image(dir.file("comp.exr")));
  expect_identical(single_mask, io::read_image(dir.file("mask.exr")));
}

TEST_F(Engine, HashesDependOnParamsAndInputsOnly) {
  auto hashes_of = [&](const std::vector<std::string>& sets) {
    return output_hashes(compile_ok(load(sets)));
  };
  auto base = hashes_of({});
  auto changed = hashes_of({"grade.gamma=2"});
  EXPECT_EQ(base, hashes_of({}));  // deterministic
  Graph graph = load();            // a plan points into its graph: keep the graph alive
  Plan plan = compile_ok(graph);
  for (size_t p = 0; p < plan.nodes.size(); ++p) {
    const std::string& id = plan.nodes[p].source->id;
    bool downstream = id == "grade" || id == "tint" || id == "comp" || id == "out";
    if (plan.nodes[p].output_formats.empty()) continue;
    EXPECT_EQ(base[p] != changed[p], downstream) << id;
  }
}

TEST_F(Engine, CacheEvictsLeastRecentlyUsedBeyondItsBudget) {
  auto image = [](int w) {
    auto i = std::make_shared<Image>(w, 1);
    i->add_channel("Y");
    return i;
  };
  const size_t row_bytes = 16 * sizeof(float);  // one padded row of <= 16 floats
  Cache cache(2 * row_bytes);
  cache.insert(1, image(4));
  cache.insert(2, image(4));
  EXPECT_NE(cache.find(1), nullptr);  // 1 is now the most recent
  cache.insert(3, image(4));          // evicts 2
  EXPECT_NE(cache.find(1), nullptr);
  EXPECT_EQ(cache.find(2), nullptr);
  EXPECT_NE(cache.find(3), nullptr);
  EXPECT_EQ(cache.bytes(), 2 * row_bytes);
}

// inkpass comp's batch policy: only the listed outputs are kept; the rest are dropped at
// once and never stored again.
TEST_F(Engine, CacheKeepsOnlyTheOutputsItIsToldTo) {
  auto image = std::make_shared<Image>(4, 1);
  image->add_channel("Y");
  Cache cache;
  cache.insert(1, image);
  cache.insert(2, image);
  cache.keep_only({2, 3});
  EXPECT_EQ(cache.find(1), nullptr);
  EXPECT_NE(cache.find(2), nullptr);
  cache.insert(1, image);
  cache.insert(3, image);
  EXPECT_EQ(cache.find(1), nullptr);
  EXPECT_NE(cache.find(3), nullptr);
  cache.keep_only({});
  EXPECT_EQ(cache.bytes(), 0u);
}

// The memory estimate (issue 18, --memory-limit) follows execute's schedule: each step's
// outputs live from that step until their last reader has run; a fused chain holds only its
// root's output; rows are padded as Plane pads them.
Plan compile_text(const std::string& text, const test::ScratchDir& dir, Graph& graph,
                  const CompileOptions& options, std::vector<Diagnostic>& diagnostics) {
  EXPECT_TRUE(load_graph_text(text, dir.file("g.jsonc"), nodes::registry(), {}, graph, diagnostics))
      << (diagnostics.empty() ? "" : diagnostics.front().format());
  Plan plan;
  ExitCode code = ExitCode::ok;
  compile(graph, 1, options, plan, diagnostics, code);
  return plan;
}

TEST(MemoryEstimate, HoldsEachOutputUntilItsLastReader) {
  // c (rgba) -> b1 (Blur) -> b2 (Blur) -> over(fg = b2, bg = c) -> grade -> out. c is held
  // until Over has run; b1 goes when b2 has run; Grade fuses with nothing (Write reads it).
  const std::string text = R"({"format": "inkpass-graph", "version": 1, "nodes": {
      "c": {"type": "Constant", "params": {"size": [100, 10], "color": [0.5, 0.5, 0.5, 1]}},
      "b1": {"type": "Blur", "inputs": {"image": "c"}},
      "b2": {"type": "Blur", "inputs": {"image": "b1"}},
      "over": {"type": "Over", "inputs": {"fg": "b2", "bg": "c"}},
      "grade": {"type": "Grade", "inputs": {"image": "over"}},
      "out": {"type": "Write", "inputs": {"image": "grade"}, "params": {"path": "o.exr"}}}})";
  test::ScratchDir dir;
  Graph graph;
  std::vector<Diagnostic> diagnostics;
  const Plan plan = compile_text(text, dir, graph, {}, diagnostics);
  const MemoryEstimate estimate = estimate_memory(plan);
  const size_t image = 112 * 10 * 4 * sizeof(float);  // 100 floats padded to 112, 4 channels
  // Peak while b2 runs: c, b1 and b2 (Over and Grade fuse into one step, after b1 has gone).
  EXPECT_EQ(estimate.peak_bytes, 3 * image);
  ASSERT_EQ(estimate.held_at_peak.size(), 3u);
  EXPECT_EQ(plan.nodes[size_t(estimate.held_at_peak[0].first)].source->id, "c");
  EXPECT_EQ(plan.nodes[size_t(estimate.held_at_peak[2].first)].source->id, "b2");
  EXPECT_EQ(estimate.held_at_peak[1].second, image);
  // A pipelined batch's figures: after its reads a frame holds c; while it writes, grade.
  EXPECT_EQ(estimate.source_bytes, image);
  EXPECT_EQ(estimate.sink_input_bytes, image);
}

TEST(MemoryEstimate, AChainOf10000StencilsHoldsTwoImages) {
  std::string text = R"({"format": "inkpass-graph", "version": 1, "nodes": {
      "c": {"type": "Constant", "params": {"size": [16, 4]}},)";
  std::string previous = "c";
  for (int i = 0; i < 10000; ++i) {
    text += "\"b" + std::to_string(i) + "\": {\"type\": \"Blur\", \"inputs\": {\"image\": \"" +
            previous + "\"}},\n";
    previous = "b" + std::to_string(i);
  }
  text += R"("out": {"type": "Write", "inputs": {"image": ")" + previous +
          R"("}, "params": {"path": "o.exr"}}}})";
  test::ScratchDir dir;
  Graph graph;
  std::vector<Diagnostic> diagnostics;
  const Plan plan = compile_text(text, dir, graph, {}, diagnostics);
  ASSERT_EQ(plan.steps.size(), 10002u);
  EXPECT_EQ(estimate_memory(plan).peak_bytes, 2 * size_t(16 * 4 * 4) * sizeof(float));
}

TEST(MemoryEstimate, AGraphOverTheLimitIsRefusedAtCompileWithTheFigure) {
  const std::string text = R"({"format": "inkpass-graph", "version": 1, "nodes": {
      "c": {"type": "Constant", "params": {"size": [16384, 16384]}},
      "b": {"type": "Blur", "inputs": {"image": "c"}},
      "out": {"type": "Write", "inputs": {"image": "b"}, "params": {"path": "o.exr"}}}})";
  test::ScratchDir dir;
  Graph graph;
  std::vector<Diagnostic> diagnostics;
  // 16384 x 16384 x 4 channels x 4 bytes = 4 GiB per image, two held at once = 8 GiB. No
  // pixel is computed here: the check is at compile, as `inkpass validate` runs it.
  Plan plan = compile_text(text, dir, graph, {}, diagnostics);
  EXPECT_TRUE(diagnostics.empty());
  EXPECT_EQ(estimate_memory(plan).peak_bytes, size_t(8) << 30);
  CompileOptions options;
  options.memory_limit_bytes = size_t(7) << 30;
  ExitCode code = ExitCode::ok;
  EXPECT_FALSE(compile(graph, 1, options, plan, diagnostics, code));
  ASSERT_EQ(diagnostics.size(), 1u);
  EXPECT_EQ(code, ExitCode::usage);
  EXPECT_EQ(diagnostics[0].code, "memory-limit");
  EXPECT_EQ(diagnostics[0].message,
            "frame 1 holds up to 8.0 GiB of images at once (the outputs of 'c' 4.0 GiB, 'b' "
            "4.0 GiB): over the memory limit of 7.0 GiB");
  // Two frames at once need twice that; 9 GiB is enough for one frame.
  diagnostics.clear();
  options.memory_limit_bytes = size_t(9) << 30;
  EXPECT_TRUE(compile(graph, 1, options, plan, diagnostics, code));
  options.frames_at_once = 2;
  EXPECT_FALSE(compile(graph, 1, options, plan, diagnostics, code));
  ASSERT_FALSE(diagnostics.empty());
  EXPECT_NE(diagnostics.back().message.find("16.0 GiB for 2 frames at once"), std::string::npos)
      << diagnostics.back().message;
}

}  // namespace
}  // namespace inkpass::graph

namespace inkpass::graph {
namespace {

// A node type whose spec says pixel but whose node is a stencil: the defect the typed
// contract exists to catch, at compile, before the engine would call the wrong method. (Every
// registered type goes through that check in determinism_cli_test, which compiles them all.)
class MisdeclaredNode : public StencilNode {
 public:
  InferResult infer(const InferArgs&) override { return {{ImageFormat{4, 4, {"Y"}}}, {}, {}, {}}; }
  int halo_px() const override { return 0; }
  void run_rows(const RunArgs&, int, int) const override {}
};

TEST(NodeContract, AKindThatDisagreesWithTheNodeIsRefusedAtCompile) {
  NodeSpec misdeclared{"Misdeclared",
                       "filter",
                       "test",
                       NodeKind::pixel,
                       {},
                       {OutputSpec{"image", ""}},
                       {},
                       [](const NodeSetup&) { return std::make_unique<MisdeclaredNode>(); }};
  Registry registry;
  registry.add(misdeclared);
  registry.add(*nodes::registry().find("Write"));
  test::ScratchDir dir;
  Graph graph;
  std::vector<Diagnostic> diagnostics;
  ASSERT_TRUE(load_graph_text(R"({"format": "inkpass-graph", "version": 1, "nodes": {
      "m": {"type": "Misdeclared"},
      "out": {"type": "Write", "inputs": {"image": "m"}, "params": {"path": "o.exr"}}}})",
                              dir.file("g.jsonc"), registry, {}, graph, diagnostics));
  Plan plan;
  ExitCode code;
  try {
    compile(graph, 1, {}, plan, diagnostics, code);
    FAIL() << "compiled";
  } catch (const std::logic_error& e) {
    EXPECT_STREQ(e.what(), "node type Misdeclared declares kind pixel but makes a stencil node");
  }
}

}  // namespace
}  // namespace inkpass::graph
