// The compositor at 1920x1080 (design.md, speed), all in one run so the figures compare:
//
//   Kernel/<name>/reference|simd   each pixel kernel of nodes/kernels.h, scalar reference vs
//                                  Highway SIMD (the CPU's best target), one thread, row by row
//   Kernel/<name>/opencv           the OpenCV call doing the same work on the whole planes
//   Floor/memcpy/<planes>          memcpy moving the same bytes (read + written) as a kernel
//                                  that touches <planes> planes: the memory-bandwidth floor
//   Stencil/...                    Blur and Dilate as the nodes run them (strip ROIs of the
//                                  whole image over TBB, 1 and 2 threads) vs one whole-image
//                                  OpenCV call (OpenCV's own threads off, as in the nodes)
//   Graph/...                      a 13-channel AOV EXR -> Grade -> Multiply(Constant) -> Blur
//                                  -> Over -> Write PNG + EXR: (a) a full run with I/O, (b) the
//                                  interactive re-run after one Grade change with the Read
//                                  cached (compile + engine, sinks excluded), (c) (b) unfused;
//                                  both also without plane recycling (fresh pages)
//
// Rates are per channel plane: Mpixel/s is pixels of one plane per second; GB/s counts every
// byte read and written (10^9 bytes). One-thread passes (Kernel/*, Floor/*/threads:1) rate on
// CPU time, the rest on wall time. The input EXR is generated into the temp folder on the
// first run. Run (docs/performance.md):
//   build/release/tests/bench/inkpass_comp_bench --benchmark_repetitions=3
//     --benchmark_report_aggregates_only=true  (one line)

#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <string>
#include <vector>

#include "core/image.h"
#include "core/parallel.h"
#include "graph/engine.h"
#include "graph/graph.h"
#include "io/image_io.h"
#include "nodes/all_nodes.h"
#include "nodes/kernels.h"
#include "render/camera.h"
#include "render/embree_scene.h"
#include "render/renderer.h"
#include "render/scene_loader.h"

namespace {

using inkpass::Plane;
namespace k = inkpass::nodes::kernels;
namespace graph = inkpass::graph;

constexpr int kWidth = 1920, kHeight = 1080;
constexpr double kPixels = double(kWidth) * kHeight;

// Four planes of render-like values in [0, 1] (c is an alpha/mask), and an output plane.
struct Planes {
  Plane a, b, c, out;
};
Planes& planes() {
  static Planes p = [] {
    Planes made{Plane(kWidth, kHeight), Plane(kWidth, kHeight), Plane(kWidth, kHeight),
                Plane(kWidth, kHeight)};
    std::mt19937 rng(1);
    std::uniform_real_distribution<float> noise(0.0f, 0.1f);
    for (int y = 0; y < kHeight; ++y)
      for (int x = 0; x < kWidth; ++x) {
        made.a.at(x, y) = 0.9f * float(x) / kWidth + noise(rng);
        made.b.at(x, y) = 0.9f * float(y) / kHeight + noise(rng);
        made.c.at(x, y) = std::min(1.0f, 10.0f * noise(rng));
      }
    return made;
  }();
  return p;
}

cv::Mat mat_of(Plane& p) {
  return cv::Mat(p.height(), p.width(), CV_32F, p.data(), size_t(p.stride()) * sizeof(float));
}

// Counters for a pass over `planes_touched` 1080p planes (inputs + output), per iteration.
void set_rates(benchmark::State& state, int planes_touched, double pixels = kPixels) {
  const double n = double(state.iterations());
  state.counters["Mpixel/s"] = benchmark::Counter(n * pixels * 1e-6, benchmark::Counter::kIsRate);
  state.counters["GB/s"] =
      benchmark::Counter(n * pixels * 4.0 * planes_touched * 1e-9, benchmark::Counter::kIsRate);
  state.SetBytesProcessed(int64_t(n * pixels * 4.0 * planes_touched));
}

// A row kernel over every row of the planes, one thread.
template <class Row>
void run_kernel(benchmark::State& state, int planes_touched, Row row) {
  Planes& p = planes();
  for (auto _ : state) {
    for (int y = 0; y < kHeight; ++y) row(p, y);
    benchmark::ClobberMemory();
  }
  set_rates(state, planes_touched);
}

using Binary = void (*)(const float*, const float*, float*, int);
void binary_kernel(benchmark::State& state, Binary f) {
  run_kernel(state, 3, [f](Planes& p, int y) { f(p.a.row(y), p.b.row(y), p.out.row(y), kWidth); });
}

void register_kernels() {
  struct BinaryCase {
    const char* name;
    Binary reference, simd;
  };
  for (const BinaryCase& c :
       {BinaryCase{"Multiply", k::multiply_row_reference, k::multiply_row_simd},
        BinaryCase{"Add", k::add_row_reference, k::add_row_simd},
        BinaryCase{"Screen", k::screen_row_reference, k::screen_row_simd}}) {
    benchmark::RegisterBenchmark((std::string("Kernel/") + c.name + "/reference").c_str(),
                                 [f = c.reference](benchmark::State& s) { binary_kernel(s, f); });
    benchmark::RegisterBenchmark((std::string("Kernel/") + c.name + "/simd").c_str(),
                                 [f = c.simd](benchmark::State& s) { binary_kernel(s, f); });
    if (c.simd == k::multiply_row_simd)
      benchmark::RegisterBenchmark("Kernel/Multiply/opencv", [](benchmark::State& s) {
        Planes& p = planes();
        cv::Mat a = mat_of(p.a), b = mat_of(p.b), out = mat_of(p.out);
        for (auto _ : s) cv::multiply(a, b, out);
        set_rates(s, 3);
      });
    if (c.simd == k::add_row_simd)
      benchmark::RegisterBenchmark("Kernel/Add/opencv", [](benchmark::State& s) {
        Planes& p = planes();
        cv::Mat a = mat_of(p.a), b = mat_of(p.b), out = mat_of(p.out);
        for (auto _ : s) cv::add(a, b, out);
        set_rates(s, 3);
      });
  }

  for (bool simd : {false, true}) {
    const std::string suffix = simd ? "/simd" : "/reference";
    auto over = simd ? k::over_row_simd : k::over_row_reference;
    benchmark::RegisterBenchmark(("Kernel/Over" + suffix).c_str(), [over](benchmark::State& s) {
      run_kernel(s, 4, [over](Planes& p, int y) {
        over(p.a.row(y), p.c.row(y), p.b.row(y), p.out.row(y), kWidth);
      });
    });
    auto mix = simd ? k::mix_row_simd : k::mix_row_reference;
    benchmark::RegisterBenchmark(("Kernel/Mix" + suffix).c_str(), [mix](benchmark::State& s) {
      run_kernel(s, 3, [mix](Planes& p, int y) {
        mix(p.a.row(y), p.b.row(y), nullptr, 0.3f, p.out.row(y), kWidth);
      });
    });
    benchmark::RegisterBenchmark(("Kernel/MixMask" + suffix).c_str(), [mix](benchmark::State& s) {
      run_kernel(s, 4, [mix](Planes& p, int y) {
        mix(p.a.row(y), p.b.row(y), p.c.row(y), 0.3f, p.out.row(y), kWidth);
      });
    });
    auto grade = simd ? k::grade_row_simd : k::grade_row_reference;
    benchmark::RegisterBenchmark(("Kernel/Grade" + suffix).c_str(), [grade](benchmark::State& s) {
      run_kernel(s, 2, [grade](Planes& p, int y) {
        grade(p.a.row(y), {1.2f, 0.05f, 1.0f}, p.out.row(y), kWidth);
      });
    });
    benchmark::RegisterBenchmark(
        ("Kernel/GradeGamma" + suffix).c_str(), [grade](benchmark::State& s) {
          run_kernel(s, 2, [grade](Planes& p, int y) {
            grade(p.a.row(y), {1.2f, 0.05f, 1.0f / 2.2f}, p.out.row(y), kWidth);
          });
        });
  }
  // addWeighted(a, 1 - t, b, t) is Mix without a mask.
  benchmark::RegisterBenchmark("Kernel/Mix/opencv", [](benchmark::State& s) {
    Planes& p = planes();
    cv::Mat a = mat_of(p.a), b = mat_of(p.b), out = mat_of(p.out);
    for (auto _ : s) cv::addWeighted(a, 0.7, b, 0.3, 0.0, out);
    set_rates(s, 3);
  });
  // Grade with gamma in OpenCV: convertTo (scale, add) then cv::pow, two passes.
  benchmark::RegisterBenchmark("Kernel/GradeGamma/opencv", [](benchmark::State& s) {
    Planes& p = planes();
    cv::Mat a = mat_of(p.a), out = mat_of(p.out);
    for (auto _ : s) {
      a.convertTo(out, CV_32F, 1.2, 0.05);
      cv::pow(out, 1.0 / 2.2, out);
    }
    set_rates(s, 2);
  });
}

// memcpy of the bytes a kernel over `planes_touched` planes moves (half read, half
// written), on 1 or 2 threads (strips of 32 rows, as the engine).
void floor_memcpy(benchmark::State& state) {
  const int planes_touched = int(state.range(0));
  const int threads = int(state.range(1));
  inkpass::set_thread_count(threads);
  const int rows = kHeight * planes_touched / 2;
  Plane src(kWidth, rows), dst(kWidth, rows);
  src.fill(0.5f);
  const size_t row_bytes = size_t(src.stride()) * sizeof(float);
  for (auto _ : state) {
    inkpass::parallel_rows(0, rows, inkpass::kDefaultRowsPerTask, [&](int y0, int y1) {
      std::memcpy(dst.row(y0), src.row(y0), row_bytes * size_t(y1 - y0));
    });
    benchmark::ClobberMemory();
  }
  set_rates(state, planes_touched);
  inkpass::set_thread_count(0);
}

std::unique_ptr<graph::Node> make_node(const std::string& type, graph::Json params) {
  graph::NodeSetup setup{type, graph::Params(std::move(params)), "", 1, {1}};
  auto node = inkpass::nodes::registry().find(type)->make(setup);
  graph::InferArgs args;
  args.inputs = {graph::ImageFormat{kWidth, kHeight, {"Y"}}};
  args.outputs_used = {true};
  node->infer(args);
  node->prepare();
  return node;
}

// A stencil node over one 1080p plane, strips of 32 rows in parallel, as the engine runs it.
void stencil_node(benchmark::State& state, const std::string& type, graph::Json params) {
  inkpass::set_thread_count(int(state.range(0)));
  auto node = make_node(type, std::move(params));
  inkpass::Image in(kWidth, kHeight), out(kWidth, kHeight);
  in.add_channel("Y") = planes().a;
  out.add_channel("Y");
  graph::RunArgs args;
  args.inputs = {&in};
  args.outputs = {&out};
  for (auto _ : state) {
    inkpass::parallel_rows(0, kHeight, inkpass::kDefaultRowsPerTask, [&](int y0, int y1) {
      static_cast<const graph::StencilNode&>(*node).run_rows(args, y0, y1);
    });
    benchmark::ClobberMemory();
  }
  set_rates(state, 2);
  inkpass::set_thread_count(0);
}

constexpr double kSigma = 2.0;  // the Blur default: 13 taps
constexpr int kRadius = 2;      // a typical line thickening

void register_stencils() {
  benchmark::RegisterBenchmark("Stencil/Blur/node_strips",
                               [](benchmark::State& s) {
                                 stencil_node(s, "Blur", {{"sigma_px", kSigma}});
                               })
      ->ArgName("threads")
      ->Arg(1)
      ->Arg(2)
      ->UseRealTime();
  benchmark::RegisterBenchmark("Stencil/Blur/opencv_whole_image", [](benchmark::State& s) {
    Planes& p = planes();
    cv::Mat a = mat_of(p.a), out = mat_of(p.out);
    const int size = 2 * k::gaussian_radius(kSigma) + 1;
    for (auto _ : s)
      cv::GaussianBlur(a, out, cv::Size(size, size), kSigma, kSigma, cv::BORDER_REPLICATE);
    set_rates(s, 2);
  })->UseRealTime();
  benchmark::RegisterBenchmark("Stencil/Dilate/node_strips",
                               [](benchmark::State& s) {
                                 stencil_node(s, "Dilate", {{"radius_px", kRadius}});
                               })
      ->ArgName("threads")
      ->Arg(1)
      ->Arg(2)
      ->UseRealTime();
  benchmark::RegisterBenchmark("Stencil/Dilate/opencv_whole_image", [](benchmark::State& s) {
    Planes& p = planes();
    cv::Mat a = mat_of(p.a), out = mat_of(p.out);
    cv::Mat element =
        cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * kRadius + 1, 2 * kRadius + 1));
    for (auto _ : s) cv::dilate(a, out, element);
    set_rates(s, 2);
  })->UseRealTime();
}

// ---- Whole graph ----

const std::vector<std::string> kAovChannels = {
    "R", "G", "B", "A", "light.R", "light.G", "light.B", "Z", "N.X", "N.Y", "N.Z", "UV.U", "UV.V"};

std::filesystem::path bench_dir() {
  const auto dir = std::filesystem::temp_directory_path() / "inkpass-comp-bench";
  std::filesystem::create_directories(dir);
  return dir;
}

// A 13-channel 1080p AOV file like the renderer's (half, Z and UV float, zip).
std::string aov_file() {
  const std::string path = (bench_dir() / "aov.exr").string();
  if (std::filesystem::exists(path)) return path;
  inkpass::Image image(kWidth, kHeight);
  std::mt19937 rng(2);
  std::uniform_real_distribution<float> noise(0.0f, 0.02f);
  for (size_t c = 0; c < kAovChannels.size(); ++c) {
    Plane& p = image.add_channel(kAovChannels[c]);
    for (int y = 0; y < kHeight; ++y)
      for (int x = 0; x < kWidth; ++x)
        p.at(x, y) = kAovChannels[c] == "A"
                         ? (std::hypot(x - kWidth / 2, y - kHeight / 2) < 400 ? 1.0f : 0.0f)
                         : float(c + 1) * 0.05f + 0.4f * float(x) / kWidth +
                               0.3f * float(y) / kHeight + noise(rng);
  }
  inkpass::io::WriteOptions options;
  options.channel_types = {{"Z", inkpass::io::PixelType::float32},
                           {"UV.U", inkpass::io::PixelType::float32},
                           {"UV.V", inkpass::io::PixelType::float32}};
  inkpass::io::write_image(image, path, options);
  return path;
}

std::string graph_text() {
  return R"({ "format": "inkpass-graph", "version": 1, "nodes": {
    "read": { "type": "Read", "params": { "path": ")" +
         aov_file() + R"(" } },
    "grade": { "type": "Grade", "inputs": { "image": "read.beauty" },
               "params": { "gain": [1.1, 1.0, 0.9], "gamma": 1.2, "lift": 0.01 } },
    "paper": { "type": "Constant", "params": { "color": [0.95, 0.92, 0.85, 1] } },
    "tint": { "type": "Multiply", "inputs": { "a": "grade", "b": "paper" } },
    "soften": { "type": "Blur", "inputs": { "image": "tint" }, "params": { "sigma_px": 2 } },
    "background": { "type": "Constant", "params": { "color": [0.2, 0.22, 0.25, 1] } },
    "over": { "type": "Over", "inputs": { "fg": "soften", "bg": "background" } },
    "png": { "type": "Write", "inputs": { "image": "over" }, "params": { "path": "out.png" } },
    "exr": { "type": "Write", "inputs": { "image": "over" }, "params": { "path": "out.exr" } }
  } })";
}

graph::Graph load_graph() {
  graph::Graph g;
  std::vector<inkpass::Diagnostic> diagnostics;
  const std::string path = (bench_dir() / "graph.jsonc").string();
  if (!graph::load_graph_text(graph_text(), path, inkpass::nodes::registry(), {}, g, diagnostics))
    throw std::runtime_error("graph: " + diagnostics.front().format());
  return g;
}

graph::Plan compile(const graph::Graph& g, bool fuse) {
  graph::Plan plan;
  std::vector<inkpass::Diagnostic> diagnostics;
  inkpass::ExitCode code{};
  graph::CompileOptions options;
  options.fuse = fuse;
  if (!graph::compile(g, 1, options, plan, diagnostics, code))
    throw std::runtime_error("compile: " + diagnostics.front().format());
  return plan;
}

graph::GraphNode& node_of(graph::Graph& g, const std::string& id) {
  for (auto& n : g.nodes)
    if (n.id == id) return n;
  throw std::runtime_error("no node " + id);
}

double sink_seconds(const graph::Plan& plan, const graph::RunStats& stats) {
  double seconds = 0;
  for (size_t p = 0; p < plan.nodes.size(); ++p)
    if (plan.nodes[p].source->spec->kind == graph::NodeKind::sink)
      seconds += stats.nodes[p].seconds;
  return seconds;
}

// (a) Compile and run from nothing: EXR decode, the kernels, PNG and EXR encode.
void graph_full_run(benchmark::State& state) {
  inkpass::set_thread_count(2);
  inkpass::io::configure_codec_threads();
  const graph::Graph g = load_graph();
  double sinks = 0;
  for (auto _ : state) {
    graph::Cache cache;
    const graph::Plan plan = compile(g, true);
    graph::RunStats stats;
    graph::execute(plan, cache, stats);
    sinks += sink_seconds(plan, stats);
  }
  state.counters["writes_ms"] = benchmark::Counter(sinks * 1e3, benchmark::Counter::kAvgIterations);
  set_rates(state, 0);
  inkpass::set_thread_count(0);
}

// The graph of (b), (c) and the viewer's re-run, 2 threads, with a 512 MiB cache and a new
// Grade gain at each change_grade() (so nothing below the Read is cached).
struct GradeChanges {
  graph::Graph graph = load_graph();
  graph::Cache cache{size_t(512) << 20};
  int changes = 0;
  GradeChanges() {
    inkpass::set_thread_count(2);
    inkpass::io::configure_codec_threads();
  }
  void change_grade() {
    node_of(graph, "grade").params["gain"] = graph::Json::array({1.1 + 1e-4 * ++changes, 1.0, 0.9});
  }
};

// (b), (c) The interactive re-run: one Grade gain change (a new value each time, so nothing
// downstream of the Read is cached), compile, execute with the warm Cache. Timed: compile
// plus execute without the sinks (a viewer has none); the writes are reported apart.
// The cache has a 512 MiB budget and is full before timing starts, as in a viewer session
// after a few changes: every run evicts the outputs of older runs. Planes of 1 MiB and more
// are mmap'd (core/image.cpp); evicted ones are recycled for the next run's outputs, already
// faulted in. The variants without recycling get fresh pages every time (the page faults).
void graph_rerun(benchmark::State& state, bool fuse, bool recycling) {
  inkpass::set_plane_recycling_limit(recycling ? inkpass::kDefaultPlaneRecyclingBytes : 0);
  GradeChanges session;
  graph::Graph& g = session.graph;
  graph::Cache& cache = session.cache;
  const auto change_grade = [&] { session.change_grade(); };
  for (int warm = 0; warm < 8; ++warm) {  // the first reads and caches the EXR
    change_grade();
    const graph::Plan plan = compile(g, fuse);
    graph::RunStats stats;
    graph::execute(plan, cache, stats);
  }
  double compile_total = 0, sinks_total = 0;
  size_t fused_steps = 0;
  for (auto _ : state) {
    change_grade();
    const auto t0 = std::chrono::steady_clock::now();
    const graph::Plan plan = compile(g, fuse);
    const auto t1 = std::chrono::steady_clock::now();
    graph::RunStats stats;
    graph::execute(plan, cache, stats);
    const double compile_seconds = std::chrono::duration<double>(t1 - t0).count();
    const double sinks = sink_seconds(plan, stats);
    state.SetIterationTime(compile_seconds + stats.seconds - sinks);
    if (std::getenv("COMP_BENCH_NODES"))  // per-node times, for finding where a run goes
      for (const auto& n : stats.nodes)
        std::fprintf(stderr, "%-10s %-9s runs %d cached %d %8.2f ms\n", n.id.c_str(),
                     n.type.c_str(), n.executions, n.cache_hits, n.seconds * 1e3);
    compile_total += compile_seconds;
    sinks_total += sinks;
    fused_steps = 0;
    for (const auto& step : plan.steps) fused_steps += step.fused();
    if (stats.nodes[0].cache_hits != 1 || stats.nodes[0].executions != 0)
      state.SkipWithError("the Read was not taken from the cache");
  }
  state.counters["compile_ms"] =
      benchmark::Counter(compile_total * 1e3, benchmark::Counter::kAvgIterations);
  state.counters["writes_ms"] =
      benchmark::Counter(sinks_total * 1e3, benchmark::Counter::kAvgIterations);
  state.counters["fused_steps"] = double(fused_steps);
  inkpass::set_thread_count(0);
  inkpass::set_plane_recycling_limit(inkpass::kDefaultPlaneRecyclingBytes);
}

// The viewer's re-run: the same Grade change, then evaluate() of the Over for a centred crop
// of 1/divisor of the frame's width and height (a viewer zoomed in), no sinks. divisor 1 is
// the whole frame through the same path.
void graph_viewer_rerun(benchmark::State& state, int divisor) {
  GradeChanges session;
  const int w = kWidth / divisor, h = kHeight / divisor;
  const inkpass::Region crop{(kWidth - w) / 2, (kHeight - h) / 2, (kWidth + w) / 2,
                             (kHeight + h) / 2};
  auto run = [&] {
    session.change_grade();
    const graph::Plan plan = compile(session.graph, true);
    int over = -1;
    for (size_t p = 0; p < plan.nodes.size(); ++p)
      if (plan.nodes[p].source->id == "over") over = int(p);
    graph::RunStats stats;
    graph::evaluate(plan, session.cache, stats, graph::Request{over, 0, crop});
    if (std::getenv("COMP_BENCH_NODES"))
      for (const auto& n : stats.nodes)
        std::fprintf(stderr, "%-10s %-9s runs %d cached %d %8.2f ms %10lld px\n", n.id.c_str(),
                     n.type.c_str(), n.executions, n.cache_hits, n.seconds * 1e3,
                     static_cast<long long>(n.pixels));
  };
  for (int warm = 0; warm < 8; ++warm) run();
  for (auto _ : state) run();
  state.counters["crop_px"] = double(crop.pixel_count());
  inkpass::set_thread_count(0);
}

// The toon graph (samples/graphs/toon.jsonc: CelShade, UV-space Hatch, Multiply, Outline on
// depth, normal and hull, Over) on a real 1080p render of the still life, in memory: the
// Read is cached; each run changes a parameter of CelShade, Hatch and Outline, so all three
// kernels (and Hatch's prepare: packing its TAM) run again. Timed: compile + execute without
// the Write sink. Counters: each node's time (a fused step's shared evenly, so cel, shade
// and comp are one pass of three nodes).
std::string toon_aov_file() {
  const std::string path = (bench_dir() / "toon_aov.exr").string();
  if (std::filesystem::exists(path)) return path;
  namespace render = inkpass::render;
  const auto file =
      render::SceneFile::load(std::string(INKPASS_SOURCE_DIR) + "/samples/scenes/still_life.gltf");
  const render::Scene scene = file.evaluate(0);
  const render::RayScene rays(scene, {});
  render::RenderSettings settings;
  settings.width = kWidth;
  settings.height = kHeight;
  settings.samples_per_pixel = 1;
  const render::Camera camera = render::choose_camera(scene, float(kWidth) / kHeight, {});
  inkpass::io::WriteOptions options;
  options.default_type = inkpass::io::PixelType::float32;
  options.compression = inkpass::io::Compression::none;
  inkpass::io::write_image(render::render_frame(rays, camera, settings), path, options);
  return path;
}

// `plain`: CelShade without softness_px and Outline without hysteresis, to measure what
// those two cost in the same run.
void graph_toon_rerun(benchmark::State& state, bool plain) {
  inkpass::set_thread_count(2);
  inkpass::io::configure_codec_threads();
  const std::string graph_file = std::string(INKPASS_SOURCE_DIR) + "/samples/graphs/toon.jsonc";
  graph::Graph g;
  std::vector<inkpass::Diagnostic> diagnostics;
  const std::vector<graph::ParamOverride> overrides = {
      graph::parse_param_override("aovs.path=" + toon_aov_file()),
      graph::parse_param_override("out.path=" + (bench_dir() / "toon.png").string())};
  if (!graph::load_graph(graph_file, inkpass::nodes::registry(), overrides, g, diagnostics))
    throw std::runtime_error("toon graph: " + diagnostics.front().format());
  if (plain) {
    node_of(g, "cel").params["softness_px"] = 0.0;
    node_of(g, "ink").params["hysteresis"] = 1.0;
  }
  // As graph_rerun: a 512 MiB cache, full before timing starts, so every run evicts older
  // runs' outputs and their planes are recycled (a viewer session after a few changes).
  graph::Cache cache(size_t(512) << 20);
  int change = 0;
  std::map<std::string, double> node_ms, node_min_ms;
  double min_ms = 1e30;
  auto run = [&](bool timed) {
    ++change;
    node_of(g, "cel").params["softness"] = 0.08 + 1e-5 * change;
    node_of(g, "hatch").params["rotation_deg"] = 30 + 1e-4 * change;
    node_of(g, "ink").params["width_px"] = 2 + 1e-5 * change;
    const auto t0 = std::chrono::steady_clock::now();
    const graph::Plan plan = compile(g, true);
    const auto t1 = std::chrono::steady_clock::now();
    graph::RunStats stats;
    graph::execute(plan, cache, stats);
    if (!timed) return;
    const double seconds =
        std::chrono::duration<double>(t1 - t0).count() + stats.seconds - sink_seconds(plan, stats);
    state.SetIterationTime(seconds);
    min_ms = std::min(min_ms, seconds * 1e3);
    for (const auto& n : stats.nodes)
      if (n.type != "Read" && n.type != "Write") {
        node_ms[n.id] += n.seconds * 1e3;
        auto [it, first] = node_min_ms.emplace(n.id, n.seconds * 1e3);
        if (!first) it->second = std::min(it->second, n.seconds * 1e3);
      }
  };
  for (int warm = 0; warm < 8; ++warm) run(false);
  for (auto _ : state) run(true);
  // Means, and the fastest run of each (what the machine's neighbours disturb least).
  for (const auto& [id, ms] : node_ms)
    state.counters[id + "_ms"] = benchmark::Counter(ms, benchmark::Counter::kAvgIterations);
  for (const auto& [id, ms] : node_min_ms) state.counters[id + "_min_ms"] = ms;
  state.counters["min_ms"] = min_ms;
  inkpass::set_thread_count(0);
}

// The same cel + outline work from OpenCV calls, on the same planes, 2 threads (OpenCV's
// own): HLS cel bands on the beauty (cvtColor to HLS, L quantised to 4 bands, back), Sobel
// edges of Z and of the normal's three channels thresholded into a mask, dilated to the
// line width, and the ink put over the bands. No hatching (OpenCV has nothing like it).
void graph_toon_opencv(benchmark::State& state) {
  cv::setNumThreads(2);
  inkpass::io::ReadOptions read;
  read.channels = {"R", "G", "B", "Z", "N.X", "N.Y", "N.Z"};
  const inkpass::Image aovs = inkpass::io::read_image(toon_aov_file(), read);
  auto mat = [&](const char* name) {
    const Plane& p = aovs.plane(name);
    return cv::Mat(p.height(), p.width(), CV_32F, const_cast<float*>(p.data()),
                   size_t(p.stride()) * sizeof(float));
  };
  cv::Mat rgb, hls, out;
  cv::merge(std::vector<cv::Mat>{mat("R"), mat("G"), mat("B")}, rgb);
  const cv::Mat element = cv::getStructuringElement(cv::MORPH_ELLIPSE, {5, 5});
  for (auto _ : state) {
    cv::cvtColor(rgb, hls, cv::COLOR_RGB2HLS);
    std::vector<cv::Mat> c;
    cv::split(hls, c);
    c[1].convertTo(c[1], CV_32F, 4.0);  // L in [0, 1]: 4 bands, floor, band centre
    cv::Mat bands;
    c[1].convertTo(bands, CV_32S, 1.0, -0.5);
    bands.convertTo(c[1], CV_32F, 0.25, 0.125);
    cv::merge(c, hls);
    cv::cvtColor(hls, out, cv::COLOR_HLS2RGB);
    cv::Mat edges = cv::Mat::zeros(rgb.size(), CV_8U);
    for (const char* name : {"Z", "N.X", "N.Y", "N.Z"}) {
      cv::Mat gx, gy, magnitude;
      cv::Sobel(mat(name), gx, CV_32F, 1, 0);
      cv::Sobel(mat(name), gy, CV_32F, 0, 1);
      cv::magnitude(gx, gy, magnitude);
      edges |= magnitude > 0.3f;
    }
    cv::dilate(edges, edges, element);
    out.setTo(cv::Scalar(0, 0, 0), edges);  // Outline's default ink
    benchmark::DoNotOptimize(out.data);
  }
  cv::setNumThreads(0);
}

// A whole-graph benchmark in milliseconds, `iterations` runs, on wall time (or the time the
// benchmark reports itself).
template <class Run>
void register_ms(const std::string& name, Run run, int iterations, bool manual_time = false) {
  auto* b = benchmark::RegisterBenchmark(name.c_str(), run)->Unit(benchmark::kMillisecond);
  (manual_time ? b->UseManualTime() : b->UseRealTime())->Iterations(iterations);
}

void register_graph() {
  register_ms(
      "Graph/toon_rerun_in_memory", [](benchmark::State& s) { graph_toon_rerun(s, false); }, 20,
      true);
  register_ms(
      "Graph/toon_rerun_in_memory/no_softness_px_no_hysteresis",
      [](benchmark::State& s) { graph_toon_rerun(s, true); }, 20, true);
  register_ms("Graph/toon_cel_outline/opencv", graph_toon_opencv, 10);
  for (int divisor : {1, 2, 4})
    register_ms(
        "Graph/viewer_rerun_after_grade_change/crop_1_of_" + std::to_string(divisor),
        [divisor](benchmark::State& s) { graph_viewer_rerun(s, divisor); }, 100);
  register_ms("Graph/full_run_with_io", graph_full_run, 2);
  for (bool recycling : {true, false})
    for (bool fuse : {true, false})
      benchmark::RegisterBenchmark(
          (std::string("Graph/rerun_after_grade_change/") + (fuse ? "fused" : "unfused") +
           (recycling ? "" : "_without_recycling"))
              .c_str(),
          [fuse, recycling](benchmark::State& s) { graph_rerun(s, fuse, recycling); })
          ->Unit(benchmark::kMillisecond)
          ->UseManualTime()
          ->Iterations(10);
}

}  // namespace

int main(int argc, char** argv) {
  cv::setNumThreads(0);  // as the nodes run OpenCV: single-threaded, TBB owns the threads
  register_kernels();
  // One thread: rates on CPU time, like the kernels (the machine is shared: CPU time is what
  // the pass itself took). Two threads: on wall time, like the stencils.
  benchmark::RegisterBenchmark("Floor/memcpy", floor_memcpy)
      ->ArgNames({"planes", "threads"})
      ->Args({2, 1})
      ->Args({3, 1})
      ->Args({4, 1});
  benchmark::RegisterBenchmark("Floor/memcpy", floor_memcpy)
      ->ArgNames({"planes", "threads"})
      ->Args({2, 2})
      ->UseRealTime();
  register_stencils();
  register_graph();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
