// inkpass validate: every problem of a graph file before any pixel (design.md, graph files):
// the file's own checks, then, per frame, the channels and sizes the inputs' headers give.

#include <algorithm>
#include <iostream>

#include "app/commands.h"
#include "app/graph_support.h"
#include "core/byte_size.h"
#include "graph/engine.h"

namespace inkpass::app {

Subcommand add_validate_command(CLI::App& root) {
  struct Options {
    std::string graph;
    std::string frames;
    std::vector<std::string> set;
    std::string memory_limit;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cli = root.add_subcommand("validate",
                                      "Check a graph file (syntax, nodes, params, links, channels, "
                                      "sizes) without computing pixels");
  cli->add_option("graph", o->graph, "The graph file (.jsonc)")->required();
  cli->add_option("--frames", o->frames,
                  "Frames whose input headers to check (default: the graph's, else 1)");
  cli->add_option("--set", o->set, "Override a parameter: node.param=value (repeatable)");
  cli->add_option("--memory-limit", o->memory_limit, kMemoryLimitHelp);
  return {cli, [o]() {
            const size_t memory_limit = parse_memory_limit(o->memory_limit);
            graph::Graph graph;
            if (!load_graph_for_run(o->graph, o->set, graph)) return int(ExitCode::usage);
            std::vector<int> frames = run_frames(o->frames, graph);
            ExitCode worst = ExitCode::ok;
            size_t steps = 0, nodes = 0, peak_bytes = 0;
            for (int frame : frames) {
              graph::Plan plan;
              std::vector<Diagnostic> diagnostics;
              ExitCode code = ExitCode::ok;
              graph::CompileOptions options;
              options.frames = frames;
              options.memory_limit_bytes = memory_limit;
              bool ok = graph::compile(graph, frame, options, plan, diagnostics, code);
              print_diagnostics(diagnostics);
              if (!ok) {
                // A bad input file is exit 3; any other problem is the graph's: exit 2.
                if (code == ExitCode::malformed_input || worst == ExitCode::malformed_input) {
                  worst = ExitCode::malformed_input;
                } else {
                  worst = ExitCode::usage;
                }
                break;  // the same problem would repeat for every frame
              }
              steps = plan.steps.size();
              nodes = plan.nodes.size();
              peak_bytes = std::max(peak_bytes, graph::estimate_memory(plan).peak_bytes);
            }
            if (worst != ExitCode::ok) return int(worst);
            std::cout << o->graph << ": ok (" << nodes << " nodes in " << steps << " passes, "
                      << frames.size() << (frames.size() == 1 ? " frame" : " frames")
                      << " checked, images up to " << describe_bytes(peak_bytes) << " at once)\n";
            return int(ExitCode::ok);
          }};
}

}  // namespace inkpass::app
