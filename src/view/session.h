#pragma once
// One viewer session (`inkpass view`): a graph file, the edits made in the page on top of it,
// the plan for the frame on screen and the engine's cache, kept across every change so only
// what depends on a change is computed again (Gaffer's and Nuke's viewers work the same way).
//
// Edits are --set overrides held in memory: each one is checked by loading the graph text
// with it, so the page gets the diagnostics `inkpass validate --set` prints. Save writes them
// into the file, changing only their value text (graph/graph_edit.h). The file is watched:
// when it changes on disk, it is loaded again and the edits that still apply are kept.
//
// Every method is safe to call from many threads (the HTTP server's): one mutex orders them.

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <unordered_map>
#include <vector>

#include "graph/engine.h"
#include "graph/graph.h"
#include "view/display.h"

namespace inkpass::view {

using Json = nlohmann::ordered_json;

struct SessionOptions {
  std::string graph_path;
  std::string frames;            // --frames; empty: the graph's "frames", else 1
  std::vector<std::string> set;  // --set: edits the session starts with
  size_t cache_bytes = size_t(2) << 30;
  // A plan whose images would not fit in this many bytes is refused (compile's
  // "memory-limit"): an edit that would need more is not applied, a file or frame that does
  // shows the diagnostic. 0: no limit.
  size_t memory_limit_bytes = 0;
  // Fused pixel chains are one cache entry: an edit above a chain reruns all of it. The
  // viewer keeps each node's output instead (as Nuke's viewer does), so an edit reruns only
  // the nodes below it; docs/performance.md has both figures.
  bool fuse = false;
};

struct ImageQuery {
  std::string node;
  std::string port;  // empty: the main output (a sink: the image it writes)
  std::optional<int> frame;
  DisplayRequest display;  // region empty: the whole frame; display/view empty: the graph's
};

struct ViewedImage {
  DisplayImage image;
  double compute_ms = 0;  // the engine's time for this request
  double display_ms = 0;  // the display conversion's
  double proxy = 1;       // the engine computed it at 1/proxy of the frame's size
};

// What a POST did: applied, or refused with the diagnostics that say why.
struct EditResult {
  bool applied = false;
  std::vector<Diagnostic> diagnostics;
};

class Session {
 public:
  // Loads the graph; a graph with errors still makes a session (its state shows them).
  // Throws Failure only for a bad --set or --frames.
  explicit Session(SessionOptions options);

  Json state() const;        // docs/viewer-api.md, GET /api/state
  uint64_t version() const;  // increases with every change the page must see

  EditResult set_param(const std::string& node, const std::string& param, const Json& value);
  EditResult set_position(const std::string& node, const Json& position);
  EditResult set_frame(int frame);
  // Writes the edits into the graph file (atomically) and reloads it. Returns the
  // "node.param" names written. Throws Failure when the file cannot be written.
  std::vector<std::string> save();

  // Computes a node's output for the query. Throws Failure for a bad query or a run-time
  // error (its diagnostic names the node).
  ViewedImage image(const ImageQuery& query);
  // The linear values of every channel of the viewed port at (x, y) and its display codes.
  Json probe(const ImageQuery& query, int x, int y);

  // Reloads the graph when its file's modification time, size or text changed; true when it
  // did.
  bool reload_if_changed();

  // Diagnostics as the page gets them: with the node and parameter each belongs to.
  Json describe(const std::vector<Diagnostic>& diagnostics) const;

  // `inkpass comp FILE --set node.param=value ...` for the current edits.
  std::string command() const;
  const std::string& file() const { return options_.graph_path; }  // as given

 private:
  struct ParamEdit {
    std::string node, param;
    Json value;
    // A relative path value's folder (graph::ParamOverride::base_dir): the current folder
    // for a --set of the command line; empty for a panel edit (the graph file's folder).
    std::string base_dir;
    std::string text() const;  // "node.param=value", as --set takes it
  };
  struct NodeRun {
    double ms = 0;
    std::string state = "idle";  // computed | cached | idle
  };

  void load_locked();  // the file, then the edits that still apply, then compile
  bool load_text_with(const std::vector<ParamEdit>& edits, graph::Graph& graph,
                      std::vector<Diagnostic>& diagnostics) const;
  bool compile_graph_locked(const graph::Graph& graph, graph::Plan& plan,
                            std::vector<Diagnostic>& diagnostics, double proxy = 1) const;
  // The plan at 1/proxy of the frame's size (graph/proxy.h), compiled when first asked for;
  // null when it does not compile (the full-size plan serves then).
  const graph::Plan* proxy_plan_locked(double proxy);
  // Every output hash of the plan and of its proxy.
  std::vector<std::vector<uint64_t>> all_output_hashes_locked() const;
  void adopt_plan_locked(std::unique_ptr<graph::Plan> plan, bool ok,
                         std::vector<Diagnostic> diagnostics);
  void compile_locked();
  void drop_superseded_locked(const std::vector<std::vector<uint64_t>>& before);
  int plan_index_locked(const std::string& node) const;
  // `region` (empty: the whole frame) comes back clipped to the frame; for a proxy above 1 the
  // image is the proxy's, holding that region's pixels of it (`proxy` comes back 1 when the
  // graph does not compile as that proxy).
  std::shared_ptr<const Image> evaluate_locked(const ImageQuery& query, Region& region,
                                               double& compute_ms, double& proxy);
  void ensure_frame_locked(std::optional<int> frame);
  std::pair<std::string, std::string> display_view_locked() const;
  Json diagnostic_json(const Diagnostic& d) const;
  std::string command_locked() const;
  // A relative path edit's value seen from `folder` ("" for none: the value unchanged).
  Json path_seen_from_locked(const ParamEdit& edit, const std::filesystem::path& folder) const;

  SessionOptions options_;
  mutable std::mutex mutex_;
  uint64_t version_ = 1;
  std::string text_;  // the file as last read
  std::filesystem::file_time_type mtime_{};
  uintmax_t size_ = 0;
  std::vector<ParamEdit> edits_;
  std::map<std::string, Json> position_edits_;
  std::unique_ptr<graph::Graph> graph_;
  bool graph_ok_ = false;
  std::vector<Diagnostic> load_diagnostics_;
  std::vector<int> frames_;
  int frame_ = 1;
  std::unique_ptr<graph::Plan> plan_;
  bool plan_ok_ = false;
  // The proxy of plan_ last shown (a scale of kProxies), for zoomed-out views: one, so an
  // edit compiles at most two plans; replaced with plan_. Scales that did not compile are
  // not tried again for it.
  std::unique_ptr<graph::Plan> proxy_plan_;
  std::set<double> proxy_failed_;
  std::unordered_map<std::string, int> plan_index_;  // node id -> plan index, per compile
  std::vector<Diagnostic> compile_diagnostics_;
  std::vector<Diagnostic> run_diagnostics_;
  graph::Cache cache_;
  std::map<std::string, NodeRun> runs_;
};

}  // namespace inkpass::view
