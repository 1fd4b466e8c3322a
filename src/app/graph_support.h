#pragma once
// What `comp` and `validate` share: loading a graph with --set overrides, printing
// diagnostics, and the frames a run covers.

#include <cstddef>
#include <string>
#include <vector>

#include "core/diagnostics.h"
#include "graph/graph.h"

namespace inkpass::app {

// Prints each diagnostic to stderr as "inkpass: file:line:col: error[code]: message".
void print_diagnostics(const std::vector<Diagnostic>& diagnostics);
bool has_errors(const std::vector<Diagnostic>& diagnostics);

// Loads the graph with the --set overrides; prints every diagnostic; throws nothing. False
// when the graph has errors (the caller exits 2).
bool load_graph_for_run(const std::string& path, const std::vector<std::string>& set_options,
                        graph::Graph& graph);

// --memory-limit: "16G", "512M", "1.5GiB", "800000000" (bytes), "0" or "none" (no
// limit); empty: default_memory_limit(). Throws Failure (usage, "memory-limit-syntax").
size_t parse_memory_limit(const std::string& text);
// 80% of the memory this process may use: the machine's, or less when its cgroup (a
// Slurm job, a container) sets memory.max on it or an ancestor.
size_t default_memory_limit();
inline constexpr const char* kMemoryLimitHelp =
    "Refuse a graph whose images would not fit in this much memory, before any pixel: 16G, "
    "512M, 0 for none (default: 80% of the machine's memory or of the job's cgroup limit)";

// The files the graph's sinks write for a frame, from their "path" parameters (no compile,
// so --skip-existing needs no input file of a frame it skips, and the farm knows a
// shot's outputs before its AOVs exist).
std::vector<std::string> written_files(const graph::Graph& graph, int frame);

// --frames when given, else the graph's "frames", else frame 1.
std::vector<int> run_frames(const std::string& frames_option, const graph::Graph& graph);

}  // namespace inkpass::app
