// Regions (engine.h, evaluate): a request for part of a node's output computes only what that
// part needs (each stencil's input grown by its halo), and gives exactly the pixels of the
// whole-frame result there, bit for bit, for every node type, any region, fused or not.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <random>
#include <set>
#include <string>

#include "graph/engine.h"
#include "graph/proxy.h"
#include "io/image_io.h"
#include "nodes/all_nodes.h"
#include "nodes/node_test_support.h"
#include "render/camera.h"
#include "render/embree_scene.h"
#include "render/renderer.h"
#include "render/scene_loader.h"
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
    load_text(every_node_graph(aovs), fuse);
  }
  // `text` as the graph, and `plan` compiled from it.
  void load_text(const std::string& text, bool fuse = true) {
    std::vector<Diagnostic> diagnostics;
    ASSERT_TRUE(
        load_graph_text(text, dir.file("g.jsonc"), nodes::registry(), {}, graph, diagnostics))
        << diagnostics.front().format();
    compile_into(plan, fuse, 1);
  }
  void compile_into(Plan& into, bool fuse, double proxy) {
    std::vector<Diagnostic> diagnostics;
    ExitCode code;
    CompileOptions options;
    options.fuse = fuse;
    options.proxy = proxy;
    ASSERT_TRUE(compile(graph, 1, options, into, diagnostics, code))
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

// --- Proxies (graph/proxy.h): the frame computed at 1/s of its size.

// The mean of each s x s footprint of `full` (clipped at the frame's edge), each pixel
// weighted by its area inside, in double.
Image box_filtered(const Image& full, double s) {
  const int w = int(std::ceil(full.width() / s - 1e-6)),
            h = int(std::ceil(full.height() / s - 1e-6));
  Image out(w, h);
  const Region& d = full.data_window();
  const auto overlap = [](double a0, double a1, int pixel) {
    return std::max(0.0, std::min(a1, pixel + 1.0) - std::max(a0, double(pixel)));
  };
  for (const Channel& c : full.channels()) {
    Plane& to = out.add_channel(c.name);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const double x0 = x * s, x1 = std::min((x + 1) * s, double(full.width()));
        const double y0 = y * s, y1 = std::min((y + 1) * s, double(full.height()));
        double sum = 0, area = 0;
        for (int fy = int(y0); fy < int(std::ceil(y1)); ++fy)
          for (int fx = int(x0); fx < int(std::ceil(x1)); ++fx) {
            const double weight = overlap(x0, x1, fx) * overlap(y0, y1, fy);
            sum += weight * c.plane.at(fx - d.x0, fy - d.y0);
            area += weight;
          }
        to.at(x, y) = float(sum / area);
      }
  }
  return out;
}

// The mean of |a - b| over a channel of two images of the same size (whole frames).
double mean_difference(const Image& a, const Image& b, const std::string& channel) {
  const Plane& pa = a.plane(channel);
  const Plane& pb = b.plane(channel);
  const Region& da = a.data_window();
  const Region& db = b.data_window();
  double sum = 0;
  for (int y = 0; y < a.height(); ++y)
    for (int x = 0; x < a.width(); ++x)
      sum += std::fabs(pa.at(x - da.x0, y - da.y0) - pb.at(x - db.x0, y - db.y0));
  return sum / (double(a.width()) * a.height());
}

TEST(Proxy, PixelParametersAreDividedAndClampedToTheirRange) {
  const NodeSpec& outline = *nodes::registry().find("Outline");
  const Json params = {{"width_px", 3.0},
                       {"hysteresis_px", 5},
                       {"thin_parts", 0.5},
                       {"styles", {{"crease", {{"width_px", 2.0}, {"color", {1, 0, 0}}}}}}};
  const Json half = params_at_proxy(outline, params, 2);
  EXPECT_EQ(half["width_px"], 1.5);
  EXPECT_EQ(half["hysteresis_px"], 3) << "2.5 rounds away from zero";
  EXPECT_EQ(half["thin_parts"], 0.5) << "not in pixels";
  EXPECT_EQ(half["styles"]["crease"]["width_px"], 1.0);
  EXPECT_EQ(half["styles"]["crease"]["color"], params["styles"]["crease"]["color"]);
  const Json eighth = params_at_proxy(outline, params, 8);
  EXPECT_EQ(eighth["width_px"], 0.5) << "clamped to width_px's minimum";
  EXPECT_EQ(eighth["styles"]["crease"]["width_px"], 0.5) << "clamped to width_px's range too";
  EXPECT_EQ(eighth["hysteresis_px"], 1);
  EXPECT_EQ(params_at_proxy(outline, params, 1), params);
  const NodeSpec& blur = *nodes::registry().find("Blur");
  EXPECT_EQ(params_at_proxy(blur, {{"sigma_px", 3.0}}, 4)["sigma_px"], 0.75);
  const NodeSpec& dilate = *nodes::registry().find("Dilate");
  EXPECT_EQ(params_at_proxy(dilate, {{"radius_px", 1}}, 2)["radius_px"], 1);
  EXPECT_EQ(params_at_proxy(dilate, {{"radius_px", 1}}, 4)["radius_px"], 1) << "does not vanish";
  EXPECT_EQ(params_at_proxy(dilate, {{"radius_px", 0}}, 4)["radius_px"], 0);
  EXPECT_EQ(params_at_proxy(dilate, {{"radius_px", 9}}, 4)["radius_px"], 2);
  // The TAM's stroke widths are in its own pixels, not the screen's.
  const NodeSpec& hatch = *nodes::registry().find("Hatch");
  const Json tam = {{"scale_px", 100.0}, {"tam", {{"width_px", 3.0}, {"radius_min_px", 1.5}}}};
  const Json hatch_half = params_at_proxy(hatch, tam, 2);
  EXPECT_EQ(hatch_half["scale_px"], 50.0);
  EXPECT_EQ(hatch_half["tam"], tam["tam"]);
}

// A source's channels come down by what they hold: colour as the footprint's mean, depth,
// normal and UV as its middle sample, UV derivatives as that sample times the scale; for
// whole and fractional scales (odd sizes: the last footprint is cut by the frame's edge).
TEST_F(Regions, AProxysSourcesAreSampledDownByWhatEachChannelHolds) {
  load();
  const Image file = io::read_image(kAovs);
  for (double s : {2.0, 3.0, 1.5, 2.5}) {
    SCOPED_TRACE("proxy " + std::to_string(s));
    Plan proxy;
    compile_into(proxy, true, s);
    const int w = int(std::ceil(128 / s)), h = int(std::ceil(96 / s));
    EXPECT_EQ(proxy.width, w);
    EXPECT_EQ(proxy.height, h);
    Cache cache;
    RunStats stats;
    const int aovs = index("aovs");
    const auto& spec = *plan.nodes[size_t(aovs)].source->spec;
    auto port = [&](const char* name) {
      return evaluate(proxy, cache, stats, Request{aovs, spec.output_index(name), {0, 0, w, h}});
    };
    auto beauty = port("beauty");
    auto depth = port("depth");
    auto uvd = port("uvd");
    auto all = port("all");
    ASSERT_EQ(beauty->width(), w);
    ASSERT_EQ(depth->width(), w);
    const Image mean = box_filtered(file, s);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        // The full pixel under the footprint's centre.
        const int fx = std::min(int((x + 0.5) * s), 127), fy = std::min(int((y + 0.5) * s), 95);
        ASSERT_NEAR(beauty->plane("R").at(x, y), mean.plane("R").at(x, y), 1e-6);
        ASSERT_NEAR(beauty->plane("A").at(x, y), mean.plane("A").at(x, y), 1e-6);
        ASSERT_EQ(depth->plane("Z").at(x, y), file.plane("Z").at(fx, fy));
        ASSERT_EQ(all->plane("Z").at(x, y), file.plane("Z").at(fx, fy)) << "by its file name";
        ASSERT_EQ(all->plane("N.X").at(x, y), file.plane("N.X").at(fx, fy));
        ASSERT_NEAR(all->plane("R").at(x, y), mean.plane("R").at(x, y), 1e-6);
        ASSERT_EQ(uvd->plane("dUdx").at(x, y), file.plane("UVd.dUdx").at(fx, fy) * float(s));
        ASSERT_EQ(all->plane("UVd.dVdy").at(x, y), file.plane("UVd.dVdy").at(fx, fy) * float(s))
            << "an earlier inkpass's name";
      }
  }
}

// Affine pixel nodes commute with the block mean: at a proxy, a chain of them gives the full
// frame's result filtered down, to float rounding.
TEST_F(Regions, AProxyOfAffinePixelNodesIsTheFullFrameFilteredDown) {
  const std::string text = R"({"format": "inkpass-graph", "version": 1, "nodes": {
    "aovs":  {"type": "Read", "params": {"path": ")" +
                           kAovs + R"("}},
    "paper": {"type": "Constant", "params": {"color": [0.95, 0.9, 0.8, 1]}},
    "lift":  {"type": "Grade", "inputs": {"image": "aovs.beauty"}, "params": {"gain": [1.5, 1.2, 0.9], "lift": 0.05}},
    "tint":  {"type": "Multiply", "inputs": {"a": "lift", "b": "paper"}},
    "comp":  {"type": "Over", "inputs": {"fg": "tint", "bg": "paper"}},
    "out":   {"type": "Write", "inputs": {"image": "comp"}, "params": {"path": "out.exr"}}
  }})";
  load_text(text);
  Plan proxy;
  compile_into(proxy, true, 2);
  Cache cache;
  RunStats stats;
  const int comp = index("comp");
  auto full = evaluate(plan, cache, stats, Request{comp, 0, Region::of_size(128, 96)});
  auto half = evaluate(proxy, cache, stats, Request{comp, 0, Region::of_size(64, 48)});
  const Image filtered = box_filtered(*full, 2);
  for (const char* c : {"R", "G", "B", "A"}) {
    SCOPED_TRACE(c);
    for (int y = 0; y < 48; ++y)
      for (int x = 0; x < 64; ++x)
        ASSERT_NEAR(half->plane(c).at(x, y), filtered.plane(c).at(x, y), 2e-6);
  }
}

// The sample toon graph (samples/graphs/toon.jsonc, with a smaller TAM) at half and quarter
// size looks like its full frame filtered down, on a 384x288 render of the still life: the
// local tone (the mean over 16x16 pixels of the full frame) stays close and the ink covers
// the same share of the frame, because lines, band edges and strokes keep their size on
// screen (their pixel parameters divided; unscaled, the ink's share doubles).
TEST_F(Regions, AProxyOfTheToonGraphLooksLikeTheFullFrameFilteredDown) {
  namespace render = inkpass::render;
  const auto scene_file =
      render::SceneFile::load(std::string(INKPASS_SOURCE_DIR) + "/samples/scenes/still_life.gltf");
  const render::Scene scene = scene_file.evaluate(0);
  const render::RayScene rays(scene, {});
  render::RenderSettings settings;
  settings.width = 384;
  settings.height = 288;
  settings.samples_per_pixel = 2;
  const std::string aovs = dir.file("still_life_384.exr");
  io::write_image(render::render_frame(rays, render::choose_camera(scene, 4.0f / 3, {}), settings),
                  aovs);
  const std::string text = R"({"format": "inkpass-graph", "version": 1, "nodes": {
    "aovs":  {"type": "Read", "params": {"path": ")" +
                           aovs + R"("}},
    "cel":   {"type": "CelShade", "inputs": {"image": "aovs.light", "albedo": "aovs.albedo", "alpha": "aovs.beauty"},
              "params": {"shades_s": 0, "shades_l": 4, "softness_px": 1, "min_lightness": 0.12}},
    "hatch": {"type": "Hatch", "inputs": {"light": "aovs.light", "uv": "aovs.uv", "uvd": "aovs.uvd", "alpha": "aovs.beauty"},
              "params": {"space": "uv", "repeat": 2, "rotation_deg": 30, "tone_table": "measured",
                         "paper_color": [1.0, 0.97, 0.9], "tam": {"sizes": [32, 64, 128]}}},
    "shade": {"type": "Multiply", "inputs": {"a": "cel", "b": "hatch"}},
    "ink":   {"type": "Outline", "inputs": {"depth": "aovs.depth", "normal": "aovs.normal", "hull": "aovs.hull"},
              "params": {"width_px": 2}},
    "comp":  {"type": "Over", "inputs": {"fg": "ink", "bg": "shade"}},
    "out":   {"type": "Write", "inputs": {"image": "comp"}, "params": {"path": "toon.png"}}
  }})";
  load_text(text);
  Cache cache;
  RunStats stats;
  for (double s : {1.5, 2.0, 4.0}) {
    SCOPED_TRACE("proxy " + std::to_string(s));
    Plan proxy;
    compile_into(proxy, true, s);
    for (const char* id : {"ink", "comp", "cel", "hatch"}) {
      SCOPED_TRACE(id);
      auto full = evaluate(plan, cache, stats, Request{index(id), 0, Region::of_size(384, 288)});
      auto small =
          evaluate(proxy, cache, stats, Request{index(id), 0, Region::of_size(384 / s, 288 / s)});
      const Image filtered = box_filtered(*full, s);
      for (const auto& c : small->channel_names()) {
        const double tone =
            mean_difference(box_filtered(*small, 16 / s), box_filtered(filtered, 16 / s), c);
        EXPECT_LT(tone, s <= 2 ? 0.03 : 0.05) << c;
      }
      if (std::string(id) != "ink") continue;
      double full_ink = 0, small_ink = 0;
      for (int y = 0; y < 288; ++y)
        for (int x = 0; x < 384; ++x) full_ink += full->plane("A").at(x, y);
      for (int y = 0; y < small->height(); ++y)
        for (int x = 0; x < small->width(); ++x) small_ink += small->plane("A").at(x, y);
      const double ratio = (small_ink * s * s) / full_ink;
      // At a quarter, 2 px lines are at Outline's 0.5 px floor, and its anti-aliasing cannot
      // draw a line that thin as thin: their share grows, but by less than unscaled lines'.
      EXPECT_GT(ratio, 0.8);
      EXPECT_LT(ratio, s <= 2 ? 1.25 : 2.25);
    }
  }
}

// A region of a proxy is the crop of the whole proxy frame, bit for bit, for every node.
TEST_F(Regions, AProxysRegionEqualsTheCropOfItsWholeFrame) {
  load();
  for (double s : {2.0, 1.5}) {
    Plan proxy;
    compile_into(proxy, true, s);
    const Region region{9, 5, 41, 29};
    for (size_t p = 0; p < proxy.nodes.size(); ++p) {
      if (proxy.nodes[p].source->spec->kind == NodeKind::sink) continue;
      SCOPED_TRACE(proxy.nodes[p].source->id + " at 1/" + std::to_string(s));
      Cache whole_cache, cache;
      RunStats stats;
      auto whole = evaluate(proxy, whole_cache, stats,
                            Request{int(p), 0, Region::of_size(proxy.width, proxy.height)});
      auto part = evaluate(proxy, cache, stats, Request{int(p), 0, region});
      EXPECT_EQ(first_difference(*part, *whole, region), "");
    }
  }
}

// A proxy and the full-size plan share the source's file read through the cache, and a proxy
// plan refuses to run its sinks (they would write the small frame over the real one).
TEST_F(Regions, AProxySharesTheFullSizeReadAndWritesNothing) {
  load();
  Plan proxy;
  compile_into(proxy, true, 4);
  Cache cache;
  RunStats stats;
  evaluate(plan, cache, stats, Request{index("comp"), 0, Region::of_size(128, 96)});
  const size_t hits = cache.hits();
  RunStats proxy_stats;
  auto small = evaluate(proxy, cache, proxy_stats, Request{index("comp"), 0, {0, 0, 32, 24}});
  EXPECT_EQ(small->width(), 32);
  EXPECT_EQ(small->height(), 24);
  // Each source output once, at full size (the Read's 8 linked ports, the Constant); nothing
  // else the proxy computes is the full frame's.
  EXPECT_EQ(cache.hits() - hits, 9u);
  EXPECT_THROW(execute(proxy, cache, proxy_stats), std::logic_error);
}

}  // namespace
}  // namespace inkpass::graph
