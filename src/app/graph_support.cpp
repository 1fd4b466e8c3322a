#include "app/graph_support.h"

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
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

size_t parse_memory_limit(const std::string& text) {
  if (text.empty()) return default_memory_limit();
  if (text == "0" || text == "none") return 0;
  size_t used = 0;
  double value = -1;
  try {
    value = std::stod(text, &used);
  } catch (const std::exception&) {
  }
  std::string unit = text.substr(std::min(used, text.size()));
  std::transform(unit.begin(), unit.end(), unit.begin(),
                 [](unsigned char c) { return char(std::toupper(c)); });
  if (unit.size() == 3 && unit[1] == 'I' && unit[2] == 'B') unit.resize(1);  // GiB -> G
  const std::string units = "KMGT";
  double scale = 1;
  if (!unit.empty() && unit != "B") {
    const size_t at = unit.size() == 1 ? units.find(unit[0]) : std::string::npos;
    scale = at == std::string::npos ? -1 : std::pow(1024.0, double(at + 1));
  }
  const double bytes = value * scale;
  if (!(value >= 0) || scale < 0 || !std::isfinite(bytes) || bytes > 9.0e18) {
    throw Failure({Severity::error,
                   "memory-limit-syntax",
                   "--memory-limit " + text + " is not a size",
                   {},
                   "e.g. --memory-limit 16G, 512M or 0 (no limit)"},
                  ExitCode::usage);
  }
  return size_t(bytes);
}

size_t default_memory_limit() {
  double limit = double(::sysconf(_SC_PHYS_PAGES)) * double(::sysconf(_SC_PAGESIZE));
  // cgroup v2: "0::/path" in /proc/self/cgroup; the tightest memory.max from there up.
  std::ifstream cgroups("/proc/self/cgroup");
  std::string line;
  while (std::getline(cgroups, line)) {
    if (line.rfind("0::", 0) != 0) continue;
    std::string dir = line.substr(3);
    for (;;) {
      std::ifstream max("/sys/fs/cgroup" + dir + "/memory.max");
      std::string value;
      if (max >> value && value != "max") {
        try {
          limit = std::min(limit, std::stod(value));
        } catch (const std::exception&) {
        }
      }
      if (dir.empty() || dir == "/") break;
      dir = dir.substr(0, dir.find_last_of('/'));
    }
  }
  return limit > 0 ? size_t(limit * 0.8) : 0;
}

std::vector<int> run_frames(const std::string& frames_option, const graph::Graph& graph) {
  if (!frames_option.empty()) return io::parse_frame_spec(frames_option);
  if (graph.frames) return io::parse_frame_spec(*graph.frames);
  return {1};
}

}  // namespace inkpass::app
