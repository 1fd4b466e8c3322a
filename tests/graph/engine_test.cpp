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

// Same channels, same bits (tests/nodes/node_test_support.h).
void expect_identical(const Image& a, const Image& b) {
  EXPECT_EQ(test::first_bit_difference(a, b), "");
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

}  // namespace
}  // namespace inkpass::graph

namespace inkpass::graph {
namespace {

// A node type whose spec says pixel but whose node is a stencil: the defect the typed
// contract exists to catch, at compile, before the engine would call the wrong method. (Every
// registered type goes through that check in determinism_cli_test, which compiles them all.)
class MisdeclaredNode : public StencilNode {
 public:
  InferResult infer(const InferArgs&) override { return {{ImageFormat{4, 4, {"Y"}}}, {}, {}}; }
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
