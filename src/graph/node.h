#pragma once
// What a node is (design.md, nodes): a node declares, the engine schedules.
//
// A NodeSpec gives the node's typed ports, its parameters (default, range, doc string)
// and its kind; a Node object, made per compile from the resolved parameters, infers its
// output formats from its input formats (headers only, no pixels) and computes pixels when
// the engine asks. Threads, strips, fusion, caching and memory belong to the engine. A node
// derives from the base of its kind, which fixes the method the engine calls, so the kind a
// spec declares and what its node does cannot disagree (compile() checks the two match):
//
//   kind     base         the engine calls                         with
//   source   SourceNode   run(args)                                no inputs; outputs to fill
//   pixel    PixelNode    process_row(args) per row, fused chains  one row of every input
//                                                                  channel; writes all of
//                                                                  every output row
//   stencil  StencilNode  run_rows(args, y0, y1) per strip         input windows halo_px()
//                                                                  beyond the output region
//   sink     SinkNode     run(args) once                           whole inputs; writes files
//
// Inside the graph colour is scene-linear Rec.709, premultiplied; channels keep the base
// names of their AOV ("R","G","B","A", "X","Y","Z", "U","V").

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/aov.h"
#include "core/diagnostics.h"
#include "core/hash.h"
#include "core/image.h"
#include "graph/jsonc.h"

namespace inkpass::graph {

enum class NodeKind { source, pixel, stencil, sink };
const char* to_string(NodeKind kind);

enum class ParamType {
  boolean,
  integer,
  number,
  string,
  choice,  // one of `choices`
  color,   // [r, g, b] or [r, g, b, a], or one number for grey
  size,    // [width, height] in pixels
  path,    // a file name: relative to the graph file's folder, frame tokens allowed
  object,  // a JSON object the node checks itself (channel maps)
};
const char* to_string(ParamType type);

struct ParamSpec {
  std::string name;
  ParamType type = ParamType::number;
  Json default_value;  // null: required
  std::string doc;
  double min = -std::numeric_limits<double>::infinity();  // numbers, integers, colour parts
  double max = std::numeric_limits<double>::infinity();
  std::vector<std::string> choices;  // for choice
};

struct InputSpec {
  std::string name;
  std::string doc;
  bool optional = false;
  int channel_count = 0;                     // 0: any number of channels
  std::vector<std::string> needed_channels;  // channels that must be present ("A")
};

struct OutputSpec {
  std::string name;
  std::string doc;
};

// The size and channels of an image flowing along a link, known at compile time.
struct ImageFormat {
  int width = 0;
  int height = 0;
  std::vector<std::string> channels;
  bool empty() const { return channels.empty(); }
  int channel_index(std::string_view name) const;  // -1 when absent
  bool operator==(const ImageFormat&) const = default;
};
std::string describe_channels(const std::vector<std::string>& channels);  // "R,G,B,A"

// Resolved parameter values (defaults, then the graph file, then --set), checked
// against the spec before any node sees them.
class Params {
 public:
  Params() = default;
  explicit Params(Json values) : values_(std::move(values)) {}
  bool boolean(const std::string& name) const { return values_.at(name).get<bool>(); }
  int64_t integer(const std::string& name) const { return values_.at(name).get<int64_t>(); }
  double number(const std::string& name) const { return values_.at(name).get<double>(); }
  const std::string& string(const std::string& name) const {
    return values_.at(name).get_ref<const std::string&>();
  }
  std::array<float, 4> color(const std::string& name) const;  // grey/RGB get alpha 1
  std::array<int, 2> size(const std::string& name) const;
  const Json& json(const std::string& name) const { return values_.at(name); }
  const Json& all() const { return values_; }

 private:
  Json values_ = Json::object();
};

// What a node knows of its place in the graph when it is made.
struct NodeSetup {
  std::string id;
  Params params;
  std::string graph_dir;  // relative paths resolve from here
  int frame = 1;
  // The run's frames (the engine applies --missing-frame for every source: CompileOptions).
  std::vector<int> frames;
  // A path parameter made absolute with the frame number substituted.
  std::string resolve_path(const std::string& param) const { return resolve_path(param, frame); }
  std::string resolve_path(const std::string& param, int for_frame) const;
};

// A problem found by a node while inferring formats; the engine adds the file location
// (of `param` when given, else of `input`, else of the node).
struct NodeProblem {
  std::string code;
  std::string message;
  std::string param;
  std::string input;
  std::string hint;
  ExitCode exit_code = ExitCode::usage;  // malformed_input for a bad input file
};

struct InferArgs {
  std::vector<std::optional<ImageFormat>> inputs;  // per input port; nullopt: not linked
  std::vector<bool> outputs_used;                  // per output port: does anything read it
  // The graph's size (its first source's), for sources whose size follows the graph
  // (a Constant with size [0, 0]); 0 x 0 while the sources themselves are inferred.
  int graph_width = 0;
  int graph_height = 0;
};

struct InferResult {
  std::vector<ImageFormat> outputs;  // per output port; empty channels: not available
  std::vector<NodeProblem> problems;
  std::vector<NodeProblem> warnings;  // reported, but the node still runs
  // Linked outputs the node cannot give (a file without the channels), with why: an
  // optional input linked to one is read as unlinked, with a warning that says so; a
  // required input linked to one is this problem, as an error.
  std::vector<std::pair<size_t, NodeProblem>> unfed;
};

// One row of a pixel node: inputs[port][channel] and outputs[channel] point at `width`
// floats (rows padded to a whole number of SIMD vectors: kernels may read and write up to
// the next multiple of 16). Unlinked optional inputs have no channel pointers.
struct RowArgs {
  const float* const* const* inputs;
  float* const* outputs;
  int width;
  int y;       // the row, in display coordinates
  int x0 = 0;  // the display column of the first pixel (a multiple of kRowAlignFloats)
};

// A stencil's outputs hold the region the engine asks for (their data window), and each of
// its inputs exactly that region grown by halo_px() and clipped to the display window, with
// the start column rounded down to a multiple of kRowAlignFloats: plane coordinates are
// relative to each image's data_window(). Where an input's window ends inside the display
// window, the pixels beyond it are more than halo_px() away from every output pixel, so a
// stencil may treat every input window's edge as the frame's edge. Sources and sinks see
// whole frames (data window = display window).
struct RunArgs {
  std::vector<const Image*> inputs;  // per input port; nullptr: not linked
  std::vector<Image*> outputs;       // per output port, channels allocated; nullptr: unused
  int frame = 1;
  // Sources and sinks: what a run found worth telling but did not fail on (a Write that
  // sanitised NaN pixels); the engine reports them with the node and the frame. A stencil
  // adds to it in finish_rows() only, on one thread.
  std::vector<NodeProblem>* warnings = nullptr;
  // A stencil's counters for one run: zero before its first strip, added to by its strips
  // (from several threads), read by finish_rows().
  static constexpr int kTallies = 4;
  std::atomic<int64_t>* tallies = nullptr;
};

class Node {
 public:
  virtual ~Node() = default;
  // Set by the base of each kind (below), never by a node itself.
  virtual NodeKind kind() const = 0;
  virtual InferResult infer(const InferArgs& args) = 0;
  // Expensive setup that only running needs (Hatch generates its TAM here), called by
  // execute() once before the node first runs, after infer(); validation never calls it, and a
  // node whose output comes from the cache is never prepared.
  virtual void prepare() {}
  // Extra cache-key input for what the parameters do not capture (a file's size and
  // modification time, the frame for time-dependent nodes).
  virtual void hash_extra(Hasher&) const {}
  // Files the node reads and writes for this frame (never write over an input; the batch
  // runner's --skip-existing and --no-clobber look at the written ones; --missing-frame
  // looks at the read ones).
  virtual std::vector<std::string> files_read() const { return {}; }
  virtual std::vector<std::string> files_written() const { return {}; }
};

// Makes images from nothing but its parameters and files (Read, Constant). Its outputs come
// uninitialized: run() writes every pixel of them, or replaces their planes.
class SourceNode : public Node {
 public:
  NodeKind kind() const final { return NodeKind::source; }
  virtual void run(const RunArgs& args) const = 0;
  // How a proxy plan (CompileOptions::proxy) samples a channel of an output down: a source
  // always runs at full size, and the engine makes the proxy from that (graph/proxy.h).
  virtual ProxySample proxy_sample(int /*port*/, const std::string& /*channel*/) const {
    return ProxySample::average;
  }
};

// One output row from the same row of its inputs; the engine fuses chains of them.
class PixelNode : public Node {
 public:
  NodeKind kind() const final { return NodeKind::pixel; }
  virtual void process_row(const RowArgs& args) const = 0;
};

// Output rows [y0, y1) (display coordinates, inside the outputs' data window) from input
// windows that reach halo_px() pixels beyond the outputs' on every side (RunArgs). run_rows
// writes every pixel of those rows in every output channel: outputs come uninitialized (a
// recycled block keeps its old pixels; Regions.EveryNodeWritesAllOfItsRecycledOutputs).
class StencilNode : public Node {
 public:
  NodeKind kind() const final { return NodeKind::stencil; }
  virtual int halo_px() const = 0;
  virtual void run_rows(const RunArgs& args, int y0, int y1) const = 0;
  // After the region's last strip, on the calling thread: warnings from args.tallies.
  virtual void finish_rows(const RunArgs& /*args*/) const {}
};

// Consumes whole images and writes files (Write); never cached.
class SinkNode : public Node {
 public:
  NodeKind kind() const final { return NodeKind::sink; }
  virtual void run(const RunArgs& args) const = 0;
};

struct NodeSpec {
  std::string type;
  std::string category;  // "input/output", "channel", "merge", "colour", "filter"
  std::string doc;
  NodeKind kind = NodeKind::pixel;
  std::vector<InputSpec> inputs;
  std::vector<OutputSpec> outputs;  // the first is the main output
  std::vector<ParamSpec> params;
  std::function<std::unique_ptr<Node>(const NodeSetup&)> make;

  const ParamSpec* find_param(std::string_view name) const;
  int input_index(std::string_view name) const;   // -1 when absent
  int output_index(std::string_view name) const;  // -1 when absent
};

// The node types a graph may use, by type name.
class Registry {
 public:
  void add(const NodeSpec& spec);  // throws std::logic_error on a duplicate type
  const NodeSpec* find(std::string_view type) const;
  const std::vector<const NodeSpec*>& specs() const { return specs_; }

 private:
  std::vector<const NodeSpec*> specs_;
};

// The closest of `candidates` to `word` by edit distance, if close enough to suggest.
std::optional<std::string> did_you_mean(std::string_view word,
                                        const std::vector<std::string>& candidates);

}  // namespace inkpass::graph
