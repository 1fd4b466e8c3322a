#include "app/graph_support.h"

#include <iostream>

#include "io/frames.h"
#include "nodes/all_nodes.h"

namespace inkpass::app {

void print_diagnostics(const std::vector<Diagnostic>& diagnostics) {
  for (const auto& d : diagnostics) std::cerr << "inkpass: " << d.format() << "\n";
}

bool has_errors(const std::vector<Diagnostic>& diagnostics) {
  for (const auto& d : diagnostics)
    if (d.severity == Severity::error) return true;
  return false;
}

bool load_graph_for_run(const std::string& path, const std::vector<std::string>& set_options,
                        graph::Graph& graph) {
  std::vector<graph::ParamOverride> overrides;
  for (const auto& s : set_options) overrides.push_back(graph::parse_param_override(s));
  std::vector<Diagnostic> diagnostics;
  bool ok = graph::load_graph(path, nodes::registry(), overrides, graph, diagnostics);
  print_diagnostics(diagnostics);
  return ok;
}

std::vector<int> run_frames(const std::string& frames_option, const graph::Graph& graph) {
  if (!frames_option.empty()) return io::parse_frame_spec(frames_option);
  if (graph.frames) return io::parse_frame_spec(*graph.frames);
  return {1};
}

}  // namespace inkpass::app
