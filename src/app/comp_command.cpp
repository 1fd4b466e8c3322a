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
#include "core/byte_size.h"
#include "core/image.h"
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
  std::optional<size_t> cache_mb;  // unset: one frame's images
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

// Whether a batch may overlap its frames' stages (run_comp): 3 x `parallel` frames in flight
// hold at most `parallel` x (a frame's peak + its sources' outputs + its sinks' inputs). When
// that is over the memory limit, each batch of frames runs its stages in turn.
bool pipeline_fits(const graph::MemoryEstimate& frame, int parallel, size_t limit,
                   const std::string& graph_path) {
  const size_t overlapped =
      size_t(parallel) * (frame.peak_bytes + frame.source_bytes + frame.sink_input_bytes);
  if (limit == 0 || overlapped <= limit) return true;
  std::cerr << "inkpass: " << graph_path << ": info[pipeline-off]: frames run one stage at a "
            << "time: overlapping reads, kernels and writes would hold up to "
            << describe_bytes(overlapped) << ", over the memory limit of " << describe_bytes(limit)
            << "\n";
  return false;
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
  graph::Cache cache(o.cache_mb ? *o.cache_mb << 20 : size_t(2) << 30);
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

  graph::RunStats total_stats;
  int done = 0, failed = 0;
  ExitCode first_failure = ExitCode::ok;

  // Each frame goes through three stages, its reads, its kernels and its writes
  // (graph::FrameExecution), and a batch overlaps them: while frames n compute, frames n+1
  // read and frames n-1 write, `parallel` frames to a stage (--parallel-frames). The stages
  // advance together, so at most 3 x `parallel` frames are in flight. Frames are reported
  // in order as they leave the pipeline, failed ones too.
  struct FrameWork {
    int frame = 0;
    std::vector<std::string> outputs;
    bool skipped = false;  // --skip-existing
    graph::Plan plan;
    graph::RunStats stats;
    std::unique_ptr<graph::FrameExecution> execution;
    std::vector<Diagnostic> diagnostics;
    ExitCode code = ExitCode::ok;
  };
  using Batch = std::vector<std::unique_ptr<FrameWork>>;
  auto failed_with = [](FrameWork& w, const Failure& f) {
    w.diagnostics.push_back(f.diagnostic());
    w.code = f.exit_code() == ExitCode::usage ? ExitCode::frame_failed : f.exit_code();
    w.execution.reset();
  };
  // Compile (headers only). Graph-level problems in the first frame are usage errors (exit 2,
  // before any pixel); later, a problem fails only that frame.
  auto compile_frame = [&](int frame, bool first) {
    auto w = std::make_unique<FrameWork>();
    w->frame = frame;
    w->outputs = written_files(graph, frame);
    if (o.skip_existing && all_exist(w->outputs)) {
      w->skipped = true;
      return w;
    }
    if (!graph::compile(graph, frame, compile_options, w->plan, w->diagnostics, w->code)) {
      if (w->code == ExitCode::usage && !first) w->code = ExitCode::frame_failed;
      return w;
    }
    learn_shared_outputs(w->plan);
    w->execution = std::make_unique<graph::FrameExecution>(w->plan, cache, w->stats);
    return w;
  };
  auto run_phase = [&](FrameWork& w, graph::FrameExecution::Phase phase) {
    if (!w.execution) return;  // skipped or failed
    try {
      w.execution->run(phase);
    } catch (const Failure& f) {
      failed_with(w, f);
    }
  };
  // A frame that left the pipeline: its messages, its files, the progress line.
  auto report = [&](FrameWork& w) {
    if (w.skipped) {
      // A resumed batch clears what killed runs left, also in folders it writes nothing to.
      for (const auto& f : w.outputs)
        io::remove_stale_temporaries(std::filesystem::path(f).parent_path());
      ++done;
      std::cerr << "inkpass: info[skip-existing]: frame " << w.frame
                << ": output exists, skipped\n";
      print_progress(std::cout, done + failed, int(frames.size()));
      return;
    }
    print_diagnostics(w.diagnostics);
    print_diagnostics(w.stats.warnings);
    if (w.code != ExitCode::ok) {
      std::cerr << "inkpass: error[frame-failed]: frame " << w.frame << " failed\n";
      ++failed;  // a failed frame is finished too: --skip-bad-frames ends at 100%
      if (first_failure == ExitCode::ok) first_failure = w.code;
      print_progress(std::cout, done + failed, int(frames.size()));
      return;
    }
    ++done;
    for (const auto& f : w.outputs) std::cout << "Saved: '" << f << "'\n";
    print_progress(std::cout, done + failed, int(frames.size()));
    if (total_stats.nodes.empty()) {
      total_stats = w.stats;
    } else {
      for (size_t i = 0; i < total_stats.nodes.size() && i < w.stats.nodes.size(); ++i) {
        total_stats.nodes[i].executions += w.stats.nodes[i].executions;
        total_stats.nodes[i].cache_hits += w.stats.nodes[i].cache_hits;
        total_stats.nodes[i].seconds += w.stats.nodes[i].seconds;
        total_stats.nodes[i].pixels += w.stats.nodes[i].pixels;
      }
      total_stats.seconds += w.stats.seconds;
    }
  };

  // The first frame is compiled alone, so graph problems stop the run before any pixel.
  std::unique_ptr<FrameWork> first = compile_frame(frames.front(), true);
  if (first->code == ExitCode::usage) {
    print_diagnostics(first->diagnostics);
    std::cerr << "inkpass: error[frame-failed]: frame " << first->frame << " failed\n";
    return int(ExitCode::usage);
  }
  const int parallel = std::max(1, o.parallel_frames);
  // Memory is sized from the frame: the cache holds at most what one frame makes, and freed
  // planes are kept for the next frames up to two frames' images (overlapped, a frame frees
  // its planes while the next two hold theirs: with one frame's worth, blocks were unmapped
  // and mapped again every frame, at the same peak RSS; docs/performance.md).
  // (A first frame skipped or failed has no plan: the defaults stay.)
  const graph::MemoryEstimate frame_memory = graph::estimate_memory(first->plan);
  if (frame_memory.peak_bytes > 0) {
    if (!o.cache_mb) cache.set_budget(std::max(frame_memory.peak_bytes, size_t(64) << 20));
    set_plane_recycling_limit(std::min(kDefaultPlaneRecyclingBytes, 2 * frame_memory.peak_bytes));
  }
  const bool pipelined =
      pipeline_fits(frame_memory, parallel, compile_options.memory_limit_bytes, o.graph);

  // Without --skip-bad-frames the batch ends at its first failed frame: the frames before it
  // are still written, none after it but those of its own batch (--parallel-frames) that
  // were written beside it.
  size_t stop_at = frames.size();  // index of the first failed frame, when it ends the batch
  if (first->code != ExitCode::ok && !o.skip_bad_frames) stop_at = 0;

  auto note_failures = [&](const Batch& batch, size_t first_index) {
    if (o.skip_bad_frames) return;
    for (size_t i = 0; i < batch.size(); ++i)
      if (batch[i] && batch[i]->code != ExitCode::ok) stop_at = std::min(stop_at, first_index + i);
  };
  // Batches in the read, compute and write stages, and the frame index each starts at.
  Batch reading, computing, writing;
  size_t reading_at = 0, computing_at = 0, writing_at = 0;
  size_t next = 0;  // the next frame to read
  auto take_batch = [&](Batch& batch, size_t& at) {
    at = next;
    for (; next < frames.size() && next <= stop_at && batch.size() < size_t(parallel); ++next)
      batch.push_back(next == 0 ? std::move(first) : nullptr);  // compiled in its read stage
  };
  using Phase = graph::FrameExecution::Phase;
  // A frame past the end of the batch, as it was known when a step started, is dropped from
  // every stage, its work unused; a frame that ran its writes is reported.
  size_t end_known = stop_at;
  auto abandoned = [&](size_t index) { return index > end_known; };
  take_batch(reading, reading_at);
  while (!reading.empty() || !computing.empty() || !writing.empty()) {
    end_known = stop_at;
    tbb::task_group group;
    for (size_t i = 0; i < writing.size(); ++i)
      if (!abandoned(writing_at + i)) group.run([&, i] { run_phase(*writing[i], Phase::sinks); });
    for (size_t i = 0; i < computing.size(); ++i)
      if (!abandoned(computing_at + i))
        group.run([&, i] { run_phase(*computing[i], Phase::compute); });
    for (size_t i = 0; i < reading.size(); ++i) {
      group.run([&, i] {
        auto& w = reading[i];
        if (!w) w = compile_frame(frames[reading_at + i], false);
        run_phase(*w, Phase::sources);
      });
    }
    group.wait();
    for (size_t i = 0; i < writing.size(); ++i)
      if (!abandoned(writing_at + i)) report(*writing[i]);
    note_failures(writing, writing_at);
    note_failures(computing, computing_at);
    note_failures(reading, reading_at);
    writing = std::move(computing);
    writing_at = computing_at;
    computing = std::move(reading);
    computing_at = reading_at;
    reading.clear();
    // Over the memory limit when overlapped, a batch goes through its three stages before
    // the next one reads.
    if (pipelined || (computing.empty() && writing.empty())) take_batch(reading, reading_at);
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
         "Memory for cached node outputs, MiB (default: what one frame's images take; a batch "
         "keeps only the outputs that do not depend on the frame)")
      ->check(CLI::Range(0, 1 << 20));
  cli->add_option("--memory-limit", o->memory_limit, kMemoryLimitHelp);
  return {cli, [o]() { return run_comp(*o); }};
}

}  // namespace inkpass::app
