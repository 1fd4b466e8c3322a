// inkpass comp: runs a graph file over a frame range (design.md, command line): one
// "Saved: 'path'" line per written file and farm-parsable progress lines (app/progress.h)
// after each frame on stdout, all else
// on stderr with a level. Exit codes: 0 all frames done, 1 a frame failed, 2 a graph or
// usage problem found before any frame ran, 3 a malformed input file, 130 interrupted.

#include <tbb/task_group.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <mutex>
#include <optional>
#include <unordered_set>

#include "app/commands.h"
#include "app/graph_support.h"
#include "app/progress.h"
#include "graph/engine.h"
#include "io/atomic_file.h"

namespace inkpass::app {

namespace {

struct Options {
  std::string graph;
  std::string frames;
  std::vector<std::string> set;
  bool skip_existing = false;
  bool skip_bad_frames = false;
  bool no_clobber = false;
  std::string missing_frame = "error";
  int parallel_frames = 1;
  bool stats = false;
  size_t cache_mb = 2048;
  std::string memory_limit;
};

bool all_exist(const std::vector<std::string>& files) {
  std::error_code ec;
  return std::all_of(files.begin(), files.end(),
                     [&](const std::string& f) { return std::filesystem::exists(f, ec); });
}

void print_stats(const graph::RunStats& stats) {
  std::cerr << "inkpass: info[comp-stats]: node           type        runs  cached   total ms  "
               "Mpixel/s\n";
  for (const auto& n : stats.nodes) {
    double mpixels = n.seconds > 0 ? double(n.pixels) / n.seconds / 1e6 : 0;
    std::cerr << "inkpass: info[comp-stats]: " << std::left << std::setw(14) << n.id << " "
              << std::setw(11) << n.type << std::right << std::setw(5) << n.executions
              << std::setw(8) << n.cache_hits << std::setw(11) << std::fixed << std::setprecision(2)
              << n.seconds * 1000 << std::setw(10) << std::setprecision(1) << mpixels << "\n";
  }
  std::cerr << "inkpass: info[comp-stats]: total " << std::fixed << std::setprecision(1)
            << stats.seconds * 1000 << " ms in the engine\n";
  std::cerr.unsetf(std::ios::fixed);
}

int run_comp(const Options& o) {
  graph::Graph graph;
  if (!load_graph_for_run(o.graph, o.set, graph)) return int(ExitCode::usage);
  const std::vector<int> frames = run_frames(o.frames, graph);

  if (o.no_clobber) {
    for (int frame : frames)
      for (const auto& f : written_files(graph, frame)) {
        std::error_code ec;
        if (std::filesystem::exists(f, ec))
          fail_usage(
              "no-clobber",
              "'" + f + "' exists and --no-clobber is set (frame " + std::to_string(frame) + ")",
              "remove it, or use --skip-existing to keep it and go on");
      }
  }

  // A batch caches only what later frames ask for again: the outputs that do not depend on
  // the frame (a constant, a texture read without a frame number), which are the outputs
  // two frames' plans share. Until a second frame is compiled nothing is kept, so memory
  // stays one frame's however long the batch (issue 13); every other output is freed after
  // its last reader in the frame.
  graph::Cache cache(o.cache_mb << 20);
  cache.keep_only({});
  std::mutex hashes_mutex;
  std::optional<std::unordered_set<uint64_t>> first_frame_hashes;
  bool shared_hashes_known = false;
  auto learn_shared_outputs = [&](const graph::Plan& plan) {
    std::unordered_set<uint64_t> hashes;
    for (const auto& ports : graph::output_hashes(plan)) hashes.insert(ports.begin(), ports.end());
    std::lock_guard lock(hashes_mutex);
    if (shared_hashes_known) return;
    if (!first_frame_hashes) {
      first_frame_hashes = std::move(hashes);
      return;
    }
    std::unordered_set<uint64_t> shared;
    for (uint64_t h : hashes)
      if (first_frame_hashes->count(h)) shared.insert(h);
    cache.keep_only(std::move(shared));
    shared_hashes_known = true;
  };
  graph::CompileOptions compile_options;
  compile_options.frames = frames;
  compile_options.missing_frame = o.missing_frame;
  compile_options.memory_limit_bytes = parse_memory_limit(o.memory_limit);
  compile_options.frames_at_once = std::max(1, o.parallel_frames);

  std::mutex output_mutex;
  graph::RunStats total_stats;
  int done = 0, failed = 0;
  ExitCode first_failure = ExitCode::ok;
  bool stop = false;

  // One frame: compile (headers), run, report. Graph-level problems in the first frame are
  // usage errors (exit 2, before any pixel); later, a problem fails only that frame.
  auto run_frame = [&](int frame, bool first) -> ExitCode {
    std::vector<std::string> outputs = written_files(graph, frame);
    if (o.skip_existing && all_exist(outputs)) {
      // A resumed batch clears what killed runs left, also in folders it writes nothing to.
      for (const auto& f : outputs)
        io::remove_stale_temporaries(std::filesystem::path(f).parent_path());
      std::lock_guard lock(output_mutex);
      ++done;
      std::cerr << "inkpass: info[skip-existing]: frame " << frame << ": output exists, skipped\n";
      print_progress(std::cout, done + failed, int(frames.size()));
      return ExitCode::ok;
    }
    graph::Plan plan;
    std::vector<Diagnostic> diagnostics;
    ExitCode code = ExitCode::ok;
    bool ok = graph::compile(graph, frame, compile_options, plan, diagnostics, code);
    graph::RunStats frame_stats;
    if (ok) {
      try {
        learn_shared_outputs(plan);
        graph::execute(plan, cache, frame_stats);
      } catch (const Failure& f) {
        diagnostics.push_back(f.diagnostic());
        code = f.exit_code() == ExitCode::usage ? ExitCode::frame_failed : f.exit_code();
        ok = false;
      }
    } else if (code == ExitCode::usage && !first) {
      code = ExitCode::frame_failed;
    }
    std::lock_guard lock(output_mutex);
    print_diagnostics(diagnostics);
    print_diagnostics(frame_stats.warnings);
    if (!ok) {
      std::cerr << "inkpass: error[frame-failed]: frame " << frame << " failed\n";
      if (first && code == ExitCode::usage) return code;  // the run ends before it starts
      ++failed;  // a failed frame is finished too: --skip-bad-frames ends at 100%
      print_progress(std::cout, done + failed, int(frames.size()));
      return code;
    }
    ++done;
    for (const auto& f : outputs) std::cout << "Saved: '" << f << "'\n";
    print_progress(std::cout, done + failed, int(frames.size()));
    if (total_stats.nodes.empty()) {
      total_stats = frame_stats;
    } else {
      for (size_t i = 0; i < total_stats.nodes.size() && i < frame_stats.nodes.size(); ++i) {
        total_stats.nodes[i].executions += frame_stats.nodes[i].executions;
        total_stats.nodes[i].cache_hits += frame_stats.nodes[i].cache_hits;
        total_stats.nodes[i].seconds += frame_stats.nodes[i].seconds;
        total_stats.nodes[i].pixels += frame_stats.nodes[i].pixels;
      }
      total_stats.seconds += frame_stats.seconds;
    }
    return ExitCode::ok;
  };

  auto record = [&](ExitCode code) {
    if (code == ExitCode::ok) return;
    std::lock_guard lock(output_mutex);  // run_frame counted it in `failed`
    if (first_failure == ExitCode::ok) first_failure = code;
    if (!o.skip_bad_frames) stop = true;
  };

  // The first frame alone, so graph problems stop the run before any other frame starts.
  ExitCode first_code = run_frame(frames.front(), true);
  if (first_code == ExitCode::usage) return int(ExitCode::usage);
  record(first_code);
  const int batch = std::max(1, o.parallel_frames);
  for (size_t i = 1; i < frames.size() && !stop; i += size_t(batch)) {
    tbb::task_group group;
    for (size_t j = i; j < std::min(frames.size(), i + size_t(batch)); ++j)
      group.run([&, j] { record(run_frame(frames[j], false)); });
    group.wait();
  }
  if (o.stats) print_stats(total_stats);
  if (failed == 0) return int(ExitCode::ok);
  std::cerr << "inkpass: error[frames-failed]: " << failed << " of " << frames.size()
            << " frames failed\n";
  if (o.skip_bad_frames) return int(ExitCode::frame_failed);
  return int(first_failure);
}

}  // namespace

Subcommand add_comp_command(CLI::App& root) {
  auto o = std::make_shared<Options>();
  CLI::App* cli = root.add_subcommand("comp", "Run a node graph over a frame range");
  cli->add_option("graph", o->graph, "The graph file (.jsonc)")->required();
  cli->add_option("--frames,-f", o->frames,
                  "Frames: 1-10, 1-10x2, 1,3,5 (default: the graph's, else 1)");
  cli->add_option("--set", o->set,
                  "Override a parameter: node.param=value (repeatable; value is JSON or a word)");
  cli->add_flag("--skip-existing", o->skip_existing,
                "Skip frames whose outputs all exist (writes are atomic, so they are complete)");
  cli->add_flag("--skip-bad-frames", o->skip_bad_frames,
                "Go on after a failed frame (the exit code is still 1)");
  cli->add_flag("--no-clobber", o->no_clobber, "Refuse to start when any output file exists");
  cli->add_option(
         "--missing-frame", o->missing_frame,
         "When an input frame is absent: error, black (zeros), or hold (the nearest earlier frame)")
      ->check(CLI::IsMember({"error", "black", "hold"}));
  cli->add_option("--parallel-frames", o->parallel_frames,
                  "Frames computed at once (for I/O-bound runs)")
      ->check(CLI::Range(1, 64));
  cli->add_flag("--stats", o->stats,
                "Print per-node runs, cache hits, time and Mpixel/s to stderr");
  cli->add_option(
         "--cache-mb", o->cache_mb,
         "Memory for cached node outputs, MiB (default 2048; a batch keeps only the outputs "
         "that do not depend on the frame)")
      ->check(CLI::Range(0, 1 << 20));
  cli->add_option("--memory-limit", o->memory_limit, kMemoryLimitHelp);
  return {cli, [o]() { return run_comp(*o); }};
}

}  // namespace inkpass::app
