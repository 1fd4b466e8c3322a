// Regions (engine.h, evaluate): a request for part of a node's output computes only what that
// part needs (each stencil's input grown by its halo), and gives exactly the pixels of the
// whole-frame result there, bit for bit, for every node type, any region, fused or not.

#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <random>
#include <set>
#include <string>

#include "graph/engine.h"
#include "io/image_io.h"
#include "nodes/all_nodes.h"
#include "nodes/node_test_support.h"
#include "support/test_support.h"

namespace inkpass::graph {
namespace {

const std::string kAovs =
    std::string(INKPASS_SOURCE_DIR) + "/tests/data/comp/still_life_128x96.exr";

// Every node type of the registry on a real 128x96 render (or `aovs`); the test below checks
// that none is missing, so a new node type must be added here.
std::string every_node_graph(const std::string& aovs = kAovs) {
  return R"({"format": "inkpass-graph", "version": 1, "nodes": {
    "aovs":    {"type": "Read", "params": {"path": ")" +
         aovs + R"("}},
    "paper":   {"type": "Constant", "params": {"color": [0.95, 0.9, 0.8, 1]}},
    "soft":    {"type": "Blur", "inputs": {"image": "aovs.beauty"}, "params": {"sigma_px": 2.5}},
    "graded":  {"type": "Grade", "inputs": {"image": "soft"}, "params": {"gamma": 1.2, "lift": 0.02}},
    "cel":     {"type": "CelShade", "inputs": {"image": "graded"}, "params": {"shades_l": 4, "softness": 0.05}},
    "xyz":     {"type": "ColorSpace", "inputs": {"image": "cel"}, "params": {"to": "cie_xyz_d65"}},
    "litcel":  {"type": "CelShade", "inputs": {"image": "aovs.light", "albedo": "aovs.albedo", "alpha": "aovs.beauty"},
                "params": {"shades_l": 3, "softness_px": 1.5, "exposure": -0.5}},
    "uvhatch": {"type": "Hatch", "inputs": {"light": "aovs.light", "uv": "aovs.uv", "uvd": "aovs.uvd"},
                "params": {"space": "uv", "repeat": 2, "rotation_deg": 30, "tone_table": "measured",
                           "tam": {"sizes": [16, 32, 64]}}},
    "fdhatch": {"type": "Hatch", "inputs": {"light": "aovs.light", "uv": "aovs.uv", "alpha": "aovs.hull"},
                "params": {"space": "uv", "no_uv": "paper", "tam": {"sizes": [16, 32, 64]}}},
    "sshatch": {"type": "Hatch", "inputs": {"light": "aovs.light"},
                "params": {"scale_px": 40, "tam": {"sizes": [16, 32, 64]}}},
    "ink":     {"type": "Outline", "inputs": {"depth": "aovs.depth", "normal": "aovs.normal",
                                              "color": "aovs.albedo", "id": "aovs.hull", "hull": "aovs.hull"},
                "params": {"width_px": 3, "width_reference_depth": 4, "color_threshold": 0.3, "thin_parts": 0.5,
                           "styles": {"crease": {"width_px": 2, "color": [1, 0, 0]}, "hull": {"color": [0, 0, 1, 0.5]}}}},
    "sobel":   {"type": "Outline", "inputs": {"depth": "aovs.depth", "color": "aovs.albedo"},
                "params": {"depth_mode": "sobel", "depth_threshold": 0.05, "width_px": 1.5,
                           "color_threshold": 0.2, "hysteresis_px": 0}},
    "thick":   {"type": "Dilate", "inputs": {"image": "aovs.hull"}, "params": {"radius_px": 3}},
    "thin":    {"type": "Erode", "inputs": {"image": "thick"}, "params": {"radius_px": 2}},
    "mask":    {"type": "Shuffle", "inputs": {"image": "thin", "b": "sobel"},
                "params": {"map": {"R": "A", "G": "b.A", "B": 0.5, "A": "A"}}},
    "tinted":  {"type": "Multiply", "inputs": {"a": "xyz", "b": "paper"}},
    "shade":   {"type": "Multiply", "inputs": {"a": "tinted", "b": "uvhatch"}},
    "lit":     {"type": "Add", "inputs": {"a": "shade", "b": "litcel"}},
    "glow":    {"type": "Screen", "inputs": {"a": "lit", "b": "sshatch"}},
    "mixed":   {"type": "Mix", "inputs": {"a": "glow", "b": "fdhatch", "mask": "thin"}, "params": {"mix": 0.6}},
    "summed":  {"type": "Add", "inputs": {"a": "mixed", "b": "mask"}},
    "comp":    {"type": "Over", "inputs": {"fg": "ink", "bg": "summed"}},
    "out":     {"type": "Write", "inputs": {"image": "comp"}, "params": {"path": "out.exr", "type": "float"}}
  }})";
}

class Regions : public ::testing::Test {
 protected:
  test::ScratchDir dir;
  Graph graph;
  Plan plan;

  void load(bool fuse = true, const std::string& aovs = kAovs) {
    std::vector<Diagnostic> diagnostics;
    ASSERT_TRUE(load_graph_text(every_node_graph(aovs), dir.file("g.jsonc"), nodes::registry(), {},
                                graph, diagnostics))
        << diagnostics.front().format();
    ExitCode code;
    CompileOptions options;
    options.fuse = fuse;
    ASSERT_TRUE(compile(graph, 1, options, plan, diagnostics, code))
        << diagnostics.front().format();
  }
  int index(const std::string& id) const {
    for (size_t p = 0; p < plan.nodes.size(); ++p)
      if (plan.nodes[p].source->id == id) return int(p);
    ADD_FAILURE() << "no node " << id;
    return -1;
  }
};

// Where `part` differs from `whole` inside `region` (display coordinates), or "".
std::string first_difference(const Image& part, const Image& whole, const Region& region) {
  const Region& pd = part.data_window();
  const Region& wd = whole.data_window();
  if (part.channel_names() != whole.channel_names()) return "different channels";
  for (size_t c = 0; c < part.channels().size(); ++c) {
    const Plane& p = part.channels()[c].plane;
    const Plane& w = whole.channels()[c].plane;
    for (int y = region.y0; y < region.y1; ++y)
      for (int x = region.x0; x < region.x1; ++x) {
        const float a = p.at(x - pd.x0, y - pd.y0), b = w.at(x - wd.x0, y - wd.y0);
        if (std::memcmp(&a, &b, sizeof a) != 0)
          return part.channels()[c].name + " at (" + std::to_string(x) + ", " + std::to_string(y) +
                 "): " + std::to_string(a) + " in the region, " + std::to_string(b) +
                 " in the whole frame";
      }
  }
  return "";
}

TEST_F(Regions, TheGraphHoldsEveryNodeType) {
  load();
  std::set<std::string> used;
  for (const auto& n : graph.nodes) used.insert(n.type);
  for (const NodeSpec* spec : nodes::registry().specs())
    EXPECT_TRUE(used.count(spec->type)) << spec->type << " is missing from every_node_graph()";
}

// The core promise: every node output, asked for a region (odd sizes and offsets, at the
// frame's corners and edges, one pixel, partly outside the frame), equals the crop of the
// whole frame bit for bit, each request run on a fresh cache, fused and unfused.
TEST_F(Regions, EveryNodeOutputForARegionEqualsTheCropOfTheWholeFrame) {
  for (bool fuse : {true, false}) {
    SCOPED_TRACE(fuse ? "fused" : "unfused");
    plan = Plan{};
    graph = Graph{};
    load(fuse);
    const std::vector<Region> regions = {
        {0, 0, 128, 96},  {37, 21, 70, 55}, {0, 0, 9, 7},       {119, 89, 128, 96}, {64, 0, 65, 96},
        {5, 50, 127, 51}, {50, 40, 51, 41}, {-20, -10, 30, 20}, {100, 70, 160, 140}};
    for (size_t p = 0; p < plan.nodes.size(); ++p) {
      const PlanNode& n = plan.nodes[p];
      if (n.source->spec->kind == NodeKind::sink) continue;
      SCOPED_TRACE(n.source->id);
      Cache whole_cache;
      RunStats stats;
      const Request whole{int(p), 0, Region::of_size(128, 96)};
      auto full = evaluate(plan, whole_cache, stats, whole);
      ASSERT_EQ(full->data_window(), Region::of_size(128, 96));
      for (const Region& region : regions) {
        const Region inside = region.intersect(Region::of_size(128, 96));
        SCOPED_TRACE(std::to_string(region.x0) + "," + std::to_string(region.y0) + " - " +
                     std::to_string(region.x1) + "," + std::to_string(region.y1));
        Cache cache;
        RunStats region_stats;
        auto part = evaluate(plan, cache, region_stats, Request{int(p), 0, region});
        const Region& data = part->data_window();
        EXPECT_LE(data.x0, inside.x0);
        EXPECT_LE(data.y0, inside.y0);
        EXPECT_GE(data.x1, inside.x1);
        EXPECT_GE(data.y1, inside.y1);
        EXPECT_EQ(first_difference(*part, *full, inside), "");
      }
    }
  }
}

// Nothing outside what the request needs is computed: a pixel chain computes the region
// (its first column rounded down to 16), a stencil's inputs the region grown by its halo.
TEST_F(Regions, EachNodeComputesOnlyWhatTheRequestNeeds) {
  load();
  const Region region{37, 21, 70, 55};
  const auto regions = requested_regions(plan, {Request{index("comp"), 0, region}});
  const Region aligned{32, 21, 70, 55};
  EXPECT_EQ(regions[size_t(index("comp"))], aligned);
  EXPECT_EQ(regions[size_t(index("summed"))], aligned);
  EXPECT_EQ(regions[size_t(index("cel"))], aligned);
  // Blur's sigma 2.5 has a radius of 8; Grade reads what Blur writes.
  EXPECT_EQ(regions[size_t(index("soft"))], aligned);
  const int outline_halo =
      static_cast<const StencilNode&>(*plan.nodes[size_t(index("ink"))].node).halo_px();
  // Width 3 scaled up to 4x by depth: reach 7, plus the edge tests' 1, plus hysteresis's 6,
  // plus the thin parts' cross-sections (12 px / 0.5: 24).
  EXPECT_EQ(outline_halo, 38);
  // Outline reads the region grown by 38 (clipped at the frame's top and left); Mix and the
  // Shuffle read Erode's output at the region, Erode reads Dilate's grown by 2 (30 -> 16),
  // Dilate the Read's grown by 3; the Read serves all of them, so it is asked for their union.
  EXPECT_EQ(regions[size_t(index("ink"))], aligned);
  EXPECT_EQ(regions[size_t(index("thin"))], aligned);
  EXPECT_EQ(regions[size_t(index("thick"))], (Region{16, 19, 72, 57}));
  EXPECT_EQ(regions[size_t(index("aovs"))], (Region{0, 0, 108, 93}));
  // The whole-frame request of execute(): every node but the sink, the whole frame.
  const auto whole = requested_regions(plan, {});
  for (size_t p = 0; p < plan.nodes.size(); ++p) {
    if (plan.nodes[p].source->spec->kind == NodeKind::sink) continue;
    EXPECT_EQ(whole[p], Region::of_size(128, 96)) << plan.nodes[p].source->id;
  }

  Cache cache;
  RunStats stats;
  evaluate(plan, cache, stats, Request{index("comp"), 0, region});
  for (const auto& ns : stats.nodes) {
    if (ns.type == "Read" || ns.type == "Constant" || ns.executions == 0) continue;
    EXPECT_LT(ns.pixels, 128 * 96 / 2) << ns.id << " computed more than the request needs";
  }
  EXPECT_EQ(stats.nodes[size_t(index("out"))].executions, 0) << "a request runs no sink";
}

// A second request inside a computed region is served from the cache; a larger one is not.
TEST_F(Regions, TheCacheServesRegionsItHolds) {
  load();
  Cache cache;
  RunStats first, second, third;
  evaluate(plan, cache, first, Request{index("comp"), 0, {10, 10, 90, 80}});
  evaluate(plan, cache, second, Request{index("comp"), 0, {40, 30, 60, 50}});
  for (const auto& ns : second.nodes) EXPECT_EQ(ns.executions, 0) << ns.id;
  auto wider = evaluate(plan, cache, third, Request{index("comp"), 0, {0, 0, 128, 96}});
  EXPECT_EQ(third.nodes[size_t(index("comp"))].executions, 1);
  EXPECT_EQ(third.nodes[size_t(index("aovs"))].executions, 0) << "the Read's frame was whole";
  EXPECT_EQ(wider->data_window(), Region::of_size(128, 96));
}

// A node inside a fused chain is computed up to itself (a viewer showing it), and a request
// wholly outside the frame gives an empty image.
TEST_F(Regions, InsideAFusedChainAndOutsideTheFrame) {
  load();
  const int graded = index("graded");
  ASSERT_GE(plan.nodes[size_t(graded)].group, 0);
  Cache cache;
  RunStats stats;
  auto image = evaluate(plan, cache, stats, Request{graded, 0, {0, 0, 128, 96}});
  EXPECT_EQ(image->channel_names(), plan.nodes[size_t(graded)].output_formats[0].channels);
  EXPECT_EQ(stats.nodes[size_t(index("cel"))].executions, 0) << "after the node: not run";
  EXPECT_EQ(stats.nodes[size_t(index("comp"))].executions, 0);
  auto outside = evaluate(plan, cache, stats, Request{index("comp"), 0, {200, 200, 300, 300}});
  EXPECT_TRUE(outside->data_window().empty());
  EXPECT_THROW(evaluate(plan, cache, stats, Request{int(plan.nodes.size()), 0, {}}),
               std::invalid_argument);
}

// Pixel steps, stencils and sources get their outputs uninitialized (engine.cpp, allocate):
// recycled blocks keep their old pixels, so every node must write all of each output. Every
// node type, unfused so each output is its own allocation, on the render scaled up to 640x480
// so planes are big enough to be recycled (core/image.h), with the pool full of NaN blocks:
// every node's output equals the run on fresh pages, bit for bit.
TEST_F(Regions, EveryNodeWritesAllOfItsRecycledOutputs) {
  constexpr int kScale = 5, kW = 128 * kScale, kH = 96 * kScale;
  const Image small = io::read_image(kAovs);
  Image big(kW, kH);
  big.metadata() = small.metadata();
  for (const Channel& c : small.channels()) {
    Plane& p = big.add_channel(c.name);
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x) p.at(x, y) = c.plane.at(x / kScale, y / kScale);
  }
  const std::string path = dir.file("big_aovs.exr");
  io::WriteOptions options;
  options.default_type = io::PixelType::float32;
  io::write_image(big, path, options);
  load(false, path);
  auto outputs = [&] {
    Cache cache;
    RunStats stats;
    std::vector<std::shared_ptr<const Image>> images;
    for (size_t p = 0; p < plan.nodes.size(); ++p)
      if (plan.nodes[p].source->spec->kind != NodeKind::sink)
        images.push_back(evaluate(plan, cache, stats, Request{int(p), 0, big.region()}));
    return images;
  };
  set_plane_recycling_limit(0);
  const auto fresh = outputs();
  set_plane_recycling_limit(kDefaultPlaneRecyclingBytes);
  {
    std::vector<Plane> poison;
    for (int i = 0; i < 90; ++i) {  // one run allocates about 80 planes of that size
      poison.push_back(Plane::uninitialized(kW, kH));
      poison.back().fill(std::numeric_limits<float>::quiet_NaN());
    }
  }
  ASSERT_GE(recycled_plane_bytes(), size_t(90) << 20);
  const auto recycled = outputs();
  ASSERT_EQ(recycled.size(), fresh.size());
  size_t compared = 0;
  for (size_t p = 0, i = 0; p < plan.nodes.size(); ++p) {
    if (plan.nodes[p].source->spec->kind == NodeKind::sink) continue;
    EXPECT_EQ(test::first_bit_difference(*recycled[i], *fresh[i]), "")
        << plan.nodes[p].source->id << " (" << plan.nodes[p].source->type << ")";
    compared += fresh[i]->channels().size();
    ++i;
  }
  EXPECT_GT(compared, 50u);
}

}  // namespace
}  // namespace inkpass::graph
