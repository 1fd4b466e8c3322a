#include "app/graph_support.h"

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "core/byte_size.h"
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
  for (const auto& s : set_options) {
    overrides.push_back(graph::parse_param_override(s));
    overrides.back().base_dir = std::filesystem::current_path().string();
  }
  std::vector<Diagnostic> diagnostics;
  bool ok = graph::load_graph(path, nodes::registry(), overrides, graph, diagnostics);
  print_diagnostics(diagnostics);
  return ok;
}

size_t parse_memory_limit(const std::string& text) {
  if (text.empty()) return default_memory_limit();
  if (text == "none") return 0;
  const std::optional<size_t> bytes = parse_byte_size(text);
  if (!bytes) {
    throw Failure({Severity::error,
                   "memory-limit-syntax",
                   "--memory-limit " + text + " is not a size",
                   {},
                   "e.g. --memory-limit 16G, 512M or 0 (no limit)"},
                  ExitCode::usage);
  }
  return *bytes;
}

size_t default_memory_limit() {
  return size_t(double(memory_available_to_process()) * 0.8);
}

std::vector<std::string> written_files(const graph::Graph& graph, int frame) {
  std::vector<std::string> files;
  for (const auto& n : graph.nodes) {
    if (n.spec->kind != graph::NodeKind::sink || !n.params.contains("path")) continue;
    graph::NodeSetup setup{n.id, graph::Params(n.params), graph.dir, frame, {}};
    files.push_back(setup.resolve_path("path"));
  }
  return files;
}

std::vector<int> run_frames(const std::string& frames_option, const graph::Graph& graph) {
  if (!frames_option.empty()) return io::parse_frame_spec(frames_option);
  if (graph.frames) return io::parse_frame_spec(*graph.frames);
  return {1};
}

}  // namespace inkpass::app
