#include "support/graph_run.h"

#include <gtest/gtest.h>

#include "graph/engine.h"
#include "io/image_io.h"
#include "nodes/all_nodes.h"

namespace inkpass::test {

void write_float_exr(const Image& image, const ScratchDir& dir, const std::string& name) {
  io::WriteOptions options;
  options.default_type = io::PixelType::float32;
  io::write_image(image, dir.file(name), options);
}

void run_graph(const std::string& text, const ScratchDir& dir) {
  graph::Graph graph;
  std::vector<Diagnostic> diagnostics;
  if (!graph::load_graph_text(text, dir.file("g.jsonc"), nodes::registry(), {}, graph,
                              diagnostics)) {
    ADD_FAILURE() << diagnostics.front().format();
    return;
  }
  graph::Plan plan;
  ExitCode code;
  if (!graph::compile(graph, 1, {}, plan, diagnostics, code)) {
    ADD_FAILURE() << diagnostics.front().format();
    return;
  }
  graph::Cache cache;
  graph::RunStats stats;
  graph::execute(plan, cache, stats);
}

}  // namespace inkpass::test
