// The graph file: JSONC parse, validation and compile for one frame (every node's infer,
// no pixels), as `inkpass validate` runs it. Paths resolve inside an empty folder, so Read
// nodes meet a missing file, which is one of the errors under test.

#include <string>

#include "core/diagnostics.h"
#include "graph/engine.h"
#include "graph/graph.h"
#include "nodes/all_nodes.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace inkpass;
  const std::string_view text = fuzz::as_text(data, size);
  static const std::string path = (fuzz::scratch_folder() / "fuzz.jsonc").string();
  graph::Graph g;
  std::vector<Diagnostic> diagnostics;
  const bool loaded = graph::load_graph_text(text, path, nodes::registry(), {}, g, diagnostics);
  for (const auto& d : diagnostics) (void)d.format();
  if (!loaded) return 0;
  // Hatch generates its Tonal Art Map while it infers (about half a second, and kept for
  // the process): an input per second would starve the search. Issue 11 moves the TAM out
  // of infer(); until then Hatch graphs are validated but not compiled here.
  if (text.find("Hatch") != std::string_view::npos) return 0;
  graph::Plan plan;
  ExitCode code = ExitCode::ok;
  try {
    graph::compile(g, 1, {}, plan, diagnostics, code);
  } catch (const Failure& f) {
    (void)f.what();
  }
  return 0;
}
