#pragma once
// The compositor engine (design.md, nodes; Gaffer's hash-then-compute, Blender's fusion).
//
// compile(graph, frame): makes the node objects for one frame, infers every link's
// channels and size from the inputs' headers (no pixels), checks them against the ports,
// fuses chains of pixel nodes into one row pass, and orders the work from the outputs.
// execute(plan, cache): hashes every output from node type, resolved parameters and input
// hashes, takes from the cache what it already holds, computes the rest over TBB row
// strips (identical for any thread count), and releases buffers after their last reader.
// evaluate(plan, cache, request): the same for one node output and a region of it, each node
// computing only the pixels that region needs.

#include <chrono>
#include <list>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "graph/graph.h"
#include "graph/node.h"

namespace inkpass::graph {

struct CompileOptions {
  bool fuse = true;         // false: every pixel node is its own pass (for tests and --stats)
  std::vector<int> frames;  // the run's frames (for --missing-frame hold)
  // What a source does when its file for the frame is absent (compile applies it to every
  // source): error, black (zeros, the channels of another frame of the run) or hold (the
  // nearest earlier frame whose file exists, else the nearest later one).
  std::string missing_frame = "error";
  // Refuse (usage error "memory-limit") a plan whose images would not fit: its
  // estimate_memory() times `frames_at_once` (comp --parallel-frames) over this many bytes.
  // 0: no limit.
  size_t memory_limit_bytes = 0;
  int frames_at_once = 1;
  // From 1 to kMaxProxy, whole or not: every node computes at 1/proxy of the frame's size
  // (graph/proxy.h: sources sampled down, `*_px` parameters divided). A proxy plan serves
  // evaluate() only.
  double proxy = 1;
};

struct PlanInput {
  int node = -1;  // plan index of the producer; -1: not linked
  int port = 0;
};

struct PlanNode {
  const GraphNode* source = nullptr;
  std::unique_ptr<Node> node;
  std::vector<PlanInput> inputs;            // per input port
  std::vector<ImageFormat> output_formats;  // per output port
  std::vector<int> readers;                 // per output port: how many inputs read it
  int group = -1;                           // fused pixel group this node belongs to
  bool black = false;  // --missing-frame black: a source whose outputs are zeros, not run
  // A source in a proxy plan: what it makes, per output port, before the engine samples it
  // down to output_formats (graph/proxy.h). Empty otherwise.
  std::vector<ImageFormat> full_formats;
  mutable bool prepared = false;  // Node::prepare() has run
};

// A unit of work: one node, or a fused chain (tree) of pixel nodes run row by row.
struct PlanStep {
  std::vector<int> nodes;  // plan indices in evaluation order; the last is the root
  bool fused() const { return nodes.size() > 1; }
};

struct Plan {
  int frame = 1;
  std::vector<PlanNode> nodes;  // in dependency order (every producer before its readers)
  std::vector<PlanStep> steps;  // in execution order
  int width = 0, height = 0;    // the graph's size: the first source's (at the proxy's size)
  double proxy = 1;             // CompileOptions::proxy
};

// Compiles `graph` for one frame; the plan points into the graph, which must outlive it.
// Throws std::invalid_argument for a proxy outside 1..kMaxProxy. Appends diagnostics;
// returns false on any error, and then sets `exit_code` to usage (a graph problem) or
// malformed_input (a bad input file).
bool compile(const Graph& graph, int frame, const CompileOptions& options, Plan& plan,
             std::vector<Diagnostic>& diagnostics, ExitCode& exit_code);

// Computed node outputs by hash, kept up to a byte budget, least recently used first out.
class Cache {
 public:
  explicit Cache(size_t budget_bytes = size_t(2) << 30) : budget_(budget_bytes) {}
  // A new budget; entries over it are dropped, least recently used first.
  void set_budget(size_t budget_bytes);
  std::shared_ptr<const Image> find(uint64_t hash);
  void insert(uint64_t hash, std::shared_ptr<const Image> image);
  // Drops one entry (a viewer drops the outputs an edit superseded, so their planes go back
  // to the recycling pool, already faulted in, for the outputs that replace them).
  void erase(uint64_t hash);
  void clear();
  size_t bytes() const;
  size_t hits() const { return hits_; }

  // From now on only outputs with these hashes are kept; held entries without one are
  // dropped. A batch keeps only the outputs that do not depend on the frame (inkpass comp).
  void keep_only(std::unordered_set<uint64_t> hashes);

 private:
  void evict_over_budget();  // least recently used first; the mutex is held
  struct Entry {
    uint64_t hash;
    std::shared_ptr<const Image> image;
    size_t bytes;
  };
  mutable std::mutex mutex_;
  size_t budget_;
  size_t bytes_ = 0;
  size_t hits_ = 0;
  std::optional<std::unordered_set<uint64_t>> kept_;  // unset: every output is kept
  std::list<Entry> entries_;                          // most recently used first
  std::unordered_map<uint64_t, std::list<Entry>::iterator> index_;
};

struct NodeStats {
  std::string id;
  std::string type;
  int executions = 0;  // times the node's kernel ran (0 when its output came from the cache)
  int cache_hits = 0;
  double seconds = 0;  // a fused step's time is shared out evenly over its nodes
  int64_t pixels = 0;
};

struct RunStats {
  std::vector<NodeStats> nodes;  // by plan index; execute() accumulates into it
  double seconds = 0;
  // Warnings of the run (RunArgs::warnings), each naming its node and frame; appended to.
  std::vector<Diagnostic> warnings;
};

// Runs the plan: every sink's run() is called once (sinks are never cached). Throws
// Failure for run-time errors, which name the node, and std::logic_error for a proxy plan.
void execute(const Plan& plan, Cache& cache, RunStats& stats);

struct PlanRun;  // engine.cpp: what one run of a plan knows between its steps

// execute() cut at the file work, for a pipelined batch (inkpass comp): run(sources) makes
// the outputs of the frame's sources (its file reads), run(compute) runs its pixel and
// stencil steps, run(sinks) its sinks (its file writes), so one frame can write while the
// next computes and the one after that reads. The three phases, called once each in that
// order, do exactly what execute() does; each may run on another thread, one at a time. The
// plan, cache and stats must outlive the object. Throws as execute().
class FrameExecution {
 public:
  enum class Phase { sources, compute, sinks, done };
  FrameExecution(const Plan& plan, Cache& cache, RunStats& stats);
  ~FrameExecution();
  FrameExecution(const FrameExecution&) = delete;
  FrameExecution& operator=(const FrameExecution&) = delete;
  // Throws std::logic_error for a phase out of order.
  void run(Phase phase);

 private:
  std::unique_ptr<PlanRun> run_;
  Phase next_ = Phase::sources;
};

// One node output, for a region of its display window (a viewer's crop).
struct Request {
  int node = -1;  // plan index
  int port = 0;
  Region region;  // display coordinates; clipped to the output's display window
};

// Computes what `request` needs and nothing more (no sink runs): each node only the region
// its readers ask of it, a stencil's inputs that grown by its halo (Nuke's request pass,
// Halide's bounds inference). The result's data window contains the request's region (it
// may hold more: a source's whole frame, a column start rounded down to a multiple of 16, or
// a larger region already in the cache), and its pixels there equal, bit for bit, those of
// the whole frame. A node inside a fused chain is computed up to itself. Throws as execute().
std::shared_ptr<const Image> evaluate(const Plan& plan, Cache& cache, RunStats& stats,
                                      const Request& request);

// The region each plan node must produce (all its ports share one) for these requests, or
// for every sink's whole input when `requests` is empty; empty for nodes nothing needs.
std::vector<Region> requested_regions(const Plan& plan, const std::vector<Request>& requests);

// The image memory execute() holds at once for `plan` with nothing in the cache: each step's
// outputs, at the region the step produces, from that step until their last reader has run,
// in step order (a fused chain holds only its root's output). Node-internal buffers (row
// strips, TAMs, an encoder's chunks) are not counted: beside a frame's images they are small.
// A proxy's sources count at the proxy's size: their full-size outputs are the cache's.
struct MemoryEstimate {
  size_t peak_bytes = 0;
  // The nodes whose outputs are held then: plan index and bytes.
  std::vector<std::pair<int, size_t>> held_at_peak;
  // What a frame holds after its sources have run (their outputs) and while its sinks run
  // (their inputs): with the peak, the bound of a pipelined batch (FrameExecution).
  size_t source_bytes = 0;
  size_t sink_input_bytes = 0;
};
MemoryEstimate estimate_memory(const Plan& plan);

// The hash of every node output, by plan index and port (what the cache is keyed by).
std::vector<std::vector<uint64_t>> output_hashes(const Plan& plan);

}  // namespace inkpass::graph
