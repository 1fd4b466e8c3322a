#pragma once
// What `comp` and `validate` share: loading a graph with --set overrides, printing
// diagnostics, and the frames a run covers.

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

// --frames when given, else the graph's "frames", else frame 1.
std::vector<int> run_frames(const std::string& frames_option, const graph::Graph& graph);

}  // namespace inkpass::app
