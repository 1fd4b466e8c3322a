#include "graph/engine.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <stdexcept>

#include "core/byte_size.h"
#include "core/parallel.h"
#include "graph/proxy.h"
#include "io/atomic_file.h"

namespace inkpass::graph {

namespace {

using Clock = std::chrono::steady_clock;

std::string quote(std::string_view s) {
  return "'" + std::string(s) + "'";
}
std::string size_text(const ImageFormat& f) {
  return std::to_string(f.width) + "x" + std::to_string(f.height);
}

// The first file a node reads that does not exist; empty when all do.
std::string first_missing_file(const Node& node) {
  std::error_code ec;
  for (const std::string& file : node.files_read())
    if (!std::filesystem::exists(file, ec)) return file;
  return {};
}

// --missing-frame for a source whose file for `frame` is absent: "error" reports it; "hold"
// makes the node for the nearest earlier frame of the run whose files exist (else the nearest
// later one); "black" makes it for the first such frame and marks its outputs black (the
// channels of that frame, all zero). No such frame: an error. Leaves n.node null on error.
template <class Make, class Report>
void apply_missing_frame_policy(const Graph& graph, const GraphNode& g, int frame,
                                const CompileOptions& options, const Make& make, PlanNode& n,
                                const Report& report) {
  const std::string wanted = first_missing_file(*n.node);
  if (wanted.empty()) return;
  // The location of the node's file parameter (Read's "path").
  std::string path_param;
  for (const auto& param : g.spec->params)
    if (param.type == ParamType::path && path_param.empty()) path_param = param.name;
  const SourceLocation where =
      path_param.empty() ? graph.where_node(g) : graph.where_param(g, path_param);
  std::optional<int> substitute;
  std::unique_ptr<Node> replacement;
  if (options.missing_frame != "error") {
    std::vector<int> frames = options.frames;
    std::sort(frames.begin(), frames.end());
    if (options.missing_frame == "hold") {
      // The nearest earlier frame first, then the nearest later one.
      std::vector<int> order;
      for (auto it = frames.rbegin(); it != frames.rend(); ++it)
        if (*it < frame) order.push_back(*it);
      for (int f : frames)
        if (f > frame) order.push_back(f);
      frames = order;
    }
    for (int f : frames) {
      if (f == frame) continue;
      std::unique_ptr<Node> candidate = make(f);
      // A file that does not change with the frame is as absent for every frame.
      if (candidate->files_read() == n.node->files_read()) break;
      if (first_missing_file(*candidate).empty()) {
        substitute = f;
        replacement = std::move(candidate);
        break;
      }
    }
  }
  if (!substitute) {
    report(Severity::error, "file-missing",
           node_name(g) + ": frame " + std::to_string(frame) + ": " + wanted + " does not exist",
           where,
           options.missing_frame == "error"
               ? "--missing-frame black|hold renders it from other frames"
               : "no other frame of the run exists either",
           ExitCode::frame_failed);
    n.node.reset();
    return;
  }
  n.black = options.missing_frame == "black";
  n.node = std::move(replacement);
  report(Severity::warning, "file-missing",
         node_name(g) + ": frame " + std::to_string(frame) + ": " + wanted + " does not exist; " +
             (n.black ? "black (channels of frame " + std::to_string(*substitute) + ")"
                      : "holding frame " + std::to_string(*substitute)),
         where, {}, ExitCode::ok);
}

}  // namespace

bool compile(const Graph& graph, int frame, const CompileOptions& options, Plan& plan,
             std::vector<Diagnostic>& diagnostics, ExitCode& exit_code) {
  plan = Plan{};
  plan.frame = frame;
  if (!(options.proxy >= 1 && options.proxy <= kMaxProxy))
    throw std::invalid_argument("compile: a proxy from 1 to " + std::to_string(kMaxProxy));
  plan.proxy = options.proxy;
  exit_code = ExitCode::ok;
  bool ok = true;
  auto report = [&](Severity severity, std::string code, std::string message, SourceLocation where,
                    std::string hint, ExitCode code_exit) {
    diagnostics.push_back(Diagnostic{severity, std::move(code), std::move(message),
                                     std::move(where), std::move(hint)});
    if (severity == Severity::error) {
      ok = false;
      // A malformed input file outranks a graph problem: it is what the user must fix.
      if (exit_code != ExitCode::malformed_input) exit_code = code_exit;
    }
  };

  // Post-order from the sinks (in file order): every producer before its readers.
  std::vector<int> plan_index(graph.nodes.size(), -1);
  std::vector<int> order;
  // An explicit stack, not recursion: a chain of 100,000 nodes must not overflow the call
  // stack. Each entry is a node and the next of its inputs to visit.
  std::vector<std::pair<int, size_t>> stack;
  for (size_t sink = 0; sink < graph.nodes.size(); ++sink) {
    if (graph.nodes[sink].spec->kind != NodeKind::sink || plan_index[sink] != -1) continue;
    plan_index[sink] = -2;  // in progress (load_graph has ruled out cycles)
    stack.push_back({int(sink), 0});
    while (!stack.empty()) {
      auto& [i, next] = stack.back();
      const auto& inputs = graph.nodes[size_t(i)].inputs;
      if (next == inputs.size()) {
        plan_index[size_t(i)] = int(order.size());
        order.push_back(i);
        stack.pop_back();
        continue;
      }
      const auto& link = inputs[next++];
      if (!link) continue;
      const int j = graph.index_of(link->node);
      if (plan_index[size_t(j)] != -1) continue;
      plan_index[size_t(j)] = -2;
      stack.push_back({j, 0});
    }
  }
  for (size_t i = 0; i < graph.nodes.size(); ++i)
    if (plan_index[i] < 0)
      report(Severity::warning, "node-unused",
             node_name(graph.nodes[i]) + " feeds no output node and will not run",
             graph.where_node(graph.nodes[i]), {}, ExitCode::ok);

  plan.nodes.resize(order.size());
  for (size_t p = 0; p < order.size(); ++p) {
    const GraphNode& g = graph.nodes[size_t(order[p])];
    PlanNode& n = plan.nodes[p];
    n.source = &g;
    n.inputs.resize(g.inputs.size());
    for (size_t i = 0; i < g.inputs.size(); ++i) {
      if (!g.inputs[i]) continue;
      n.inputs[i].node = plan_index[size_t(graph.index_of(g.inputs[i]->node))];
      n.inputs[i].port = graph.find(g.inputs[i]->node)->spec->output_index(g.inputs[i]->port);
    }
    n.readers.assign(g.spec->outputs.size(), 0);
    n.output_formats.resize(g.spec->outputs.size());
  }
  for (auto& n : plan.nodes)
    for (const auto& in : n.inputs)
      if (in.node >= 0) ++plan.nodes[size_t(in.node)].readers[size_t(in.port)];

  // Make the nodes. A source whose file for this frame is absent follows
  // --missing-frame here, once for every kind of source (design.md, frames).
  std::vector<bool> broken(plan.nodes.size(), false);
  // (plan index, output port) -> why a linked output cannot be given (InferResult::unfed).
  std::map<std::pair<int, int>, NodeProblem> unfed;
  for (size_t p = 0; p < plan.nodes.size(); ++p) {
    PlanNode& n = plan.nodes[p];
    // A proxy's nodes get their pixel parameters divided; its sources run at full size.
    const bool full_size = n.source->spec->kind == NodeKind::source;
    Params params(full_size ? n.source->params
                            : params_at_proxy(*n.source->spec, n.source->params, plan.proxy));
    auto make = [&](int for_frame) {
      NodeSetup setup{n.source->id, params, graph.dir, for_frame, options.frames};
      return n.source->spec->make(setup);
    };
    try {
      n.node = make(frame);
      if (n.node->kind() != n.source->spec->kind) {
        // A defect of the node's file, not of the graph: its spec and its class disagree.
        throw std::logic_error("node type " + n.source->type + " declares kind " +
                               to_string(n.source->spec->kind) + " but makes a " +
                               to_string(n.node->kind()) + " node");
      }
      if (n.source->spec->kind == NodeKind::source)
        apply_missing_frame_policy(graph, *n.source, frame, options, make, n, report);
    } catch (const Failure& f) {
      report(Severity::error, f.diagnostic().code,
             node_name(*n.source) + ": " + f.diagnostic().message, graph.where_node(*n.source),
             f.diagnostic().hint, f.exit_code());
      broken[p] = true;
    }
    if (!n.node) broken[p] = true;
  }

  auto run_infer = [&](size_t p, int graph_width, int graph_height) -> bool {
    PlanNode& n = plan.nodes[p];
    const GraphNode& g = *n.source;
    InferArgs args;
    args.graph_width = graph_width;
    args.graph_height = graph_height;
    for (size_t o = 0; o < n.readers.size(); ++o) args.outputs_used.push_back(n.readers[o] > 0);
    for (const auto& in : n.inputs) {
      if (in.node < 0) {
        args.inputs.push_back(std::nullopt);
      } else {
        args.inputs.push_back(plan.nodes[size_t(in.node)].output_formats[size_t(in.port)]);
      }
    }
    InferResult result;
    try {
      result = n.node->infer(args);
    } catch (const Failure& f) {
      // The failure names the input file; the report points at the node, so keep both.
      const Diagnostic& d = f.diagnostic();
      std::string message = d.where.file.empty() ? d.message : d.where.file + ": " + d.message;
      result.problems.push_back(NodeProblem{d.code, message, {}, {}, d.hint, f.exit_code()});
    }

    for (const auto& problem : result.problems) {
      SourceLocation where = !problem.param.empty()   ? graph.where_param(g, problem.param)
                             : !problem.input.empty() ? graph.where_input(g, problem.input)
                                                      : graph.where_node(g);
      report(Severity::error, problem.code, node_name(g) + ": " + problem.message, where,
             problem.hint, problem.exit_code);
    }
    for (const auto& warning : result.warnings)
      report(Severity::warning, warning.code, node_name(g) + ": " + warning.message,
             warning.param.empty() ? graph.where_node(g) : graph.where_param(g, warning.param),
             warning.hint, ExitCode::ok);
    if (!result.problems.empty()) return false;
    for (auto& [port, why] : result.unfed) unfed[{int(p), int(port)}] = std::move(why);
    result.outputs.resize(n.output_formats.size());
    n.output_formats = std::move(result.outputs);
    return true;
  };

  // Sources first: the graph's size is the first source's, and sources that follow the
  // graph's size (Constant [0, 0]) need it.
  int full_width = 0, full_height = 0;
  for (size_t p = 0; p < plan.nodes.size(); ++p) {
    if (broken[p] || plan.nodes[p].source->spec->kind != NodeKind::source) continue;
    if (!run_infer(p, 0, 0)) {
      broken[p] = true;
      continue;
    }
    for (const auto& f : plan.nodes[p].output_formats) {
      if (full_width == 0 && f.width > 0) {
        full_width = f.width;
        full_height = f.height;
      }
    }
  }
  plan.width = proxy_size(full_width, plan.proxy);
  plan.height = proxy_size(full_height, plan.proxy);

  for (size_t p = 0; p < plan.nodes.size(); ++p) {
    PlanNode& n = plan.nodes[p];
    const GraphNode& g = *n.source;
    if (broken[p]) continue;
    bool inputs_ok = true;
    const ImageFormat* first_input = nullptr;
    size_t first_input_port = 0;
    for (size_t i = 0; i < n.inputs.size(); ++i) {
      auto& in = n.inputs[i];
      if (in.node < 0) continue;
      if (broken[size_t(in.node)]) {
        inputs_ok = false;  // reported at the producer; do not cascade
        continue;
      }
      const InputSpec& spec = g.spec->inputs[i];
      const ImageFormat& f = plan.nodes[size_t(in.node)].output_formats[size_t(in.port)];
      const std::string& link = g.inputs[i]->text;
      SourceLocation where = graph.where_input(g, spec.name);
      if (auto why = unfed.find({in.node, in.port}); f.empty() && why != unfed.end()) {
        const GraphNode& producer = *plan.nodes[size_t(in.node)].source;
        if (spec.optional) {
          // Read as unlinked, and said: the node does what its doc says it does then.
          report(Severity::warning, "input-unfed",
                 node_name(g) + ": input " + quote(spec.name) + " links to " + quote(link) +
                     ", which " + node_name(producer) + " cannot give (" + why->second.message +
                     "), so it is read as unlinked: " + spec.doc,
                 where, why->second.hint, ExitCode::ok);
          --plan.nodes[size_t(in.node)].readers[size_t(in.port)];
          in = PlanInput{};
          continue;
        }
        report(Severity::error, why->second.code, node_name(producer) + ": " + why->second.message,
               why->second.param.empty() ? graph.where_node(producer)
                                         : graph.where_param(producer, why->second.param),
               why->second.hint, ExitCode::usage);
        inputs_ok = false;
        continue;
      }
      if (f.empty()) {
        report(Severity::error, "channel-missing",
               node_name(g) + ": input " + quote(spec.name) + " links to " + quote(link) +
                   ", which has no channels",
               where, {}, ExitCode::usage);
        inputs_ok = false;
        continue;
      }
      if (spec.channel_count > 0 && int(f.channels.size()) != spec.channel_count) {
        report(Severity::error, "channel-mismatch",
               node_name(g) + ": input " + quote(spec.name) + " needs " +
                   std::to_string(spec.channel_count) + " channels, but " + quote(link) +
                   " gives " + std::to_string(f.channels.size()) + " (" +
                   describe_channels(f.channels) + ")",
               where,
               "link a port with " + std::to_string(spec.channel_count) +
                   " channels, or Shuffle first",
               ExitCode::usage);
        inputs_ok = false;
        continue;
      }
      for (const auto& needed : spec.needed_channels) {
        if (f.channel_index(needed) < 0) {
          report(Severity::error, "channel-missing",
                 node_name(g) + ": input " + quote(spec.name) + " needs channel " + needed +
                     ", but " + quote(link) + " gives " + describe_channels(f.channels),
                 where, "add it with a Shuffle node", ExitCode::usage);
          inputs_ok = false;
        }
      }
      if (first_input == nullptr) {
        first_input = &f;
        first_input_port = i;
      } else if (f.width != first_input->width || f.height != first_input->height) {
        report(Severity::error, "resolution-mismatch",
               node_name(g) + ": input " + quote(spec.name) + " (" + quote(link) + ") is " +
                   size_text(f) + ", but input " + quote(g.spec->inputs[first_input_port].name) +
                   " (" + quote(g.inputs[first_input_port]->text) + ") is " +
                   size_text(*first_input),
               where, "inputs of one node must have the same size", ExitCode::usage);
        inputs_ok = false;
      }
    }
    if (n.source->spec->kind == NodeKind::source) {
      // At full size; the engine samples the outputs down to the proxy's.
      if (!run_infer(p, full_width, full_height)) broken[p] = true;
      if (broken[p] || plan.proxy == 1) continue;
      n.full_formats = n.output_formats;
      for (ImageFormat& f : n.output_formats) {
        f.width = proxy_size(f.width, plan.proxy);
        f.height = proxy_size(f.height, plan.proxy);
      }
      continue;
    }
    if (!inputs_ok || !run_infer(p, plan.width, plan.height)) broken[p] = true;
  }
  if (!ok) return false;

  // Never write over an input of the same run.
  for (const auto& writer : plan.nodes) {
    for (const auto& written : writer.node->files_written()) {
      for (const auto& reader : plan.nodes) {
        for (const auto& read : reader.node->files_read()) {
          if (io::same_file(read, written))
            report(Severity::error, "write-over-input",
                   node_name(*writer.source) + " would write " + quote(written) + ", which " +
                       node_name(*reader.source) + " reads",
                   graph.where_param(*writer.source, "path"), "write to another file",
                   ExitCode::usage);
        }
      }
    }
  }
  if (!ok) return false;

  // Fusion: a pixel node whose only reader is a pixel node runs inside that reader's row
  // pass (its rows live in per-strip scratch, never in a whole image). Walk readers first.
  std::vector<int> only_reader(plan.nodes.size(), -1);
  for (size_t p = 0; p < plan.nodes.size(); ++p)
    for (const auto& in : plan.nodes[p].inputs)
      if (in.node >= 0) only_reader[size_t(in.node)] = int(p);
  std::vector<std::vector<int>> groups;
  for (size_t q = plan.nodes.size(); q-- > 0;) {
    PlanNode& n = plan.nodes[q];
    if (n.source->spec->kind != NodeKind::pixel) continue;
    int reader = only_reader[q];
    bool fusable = options.fuse && n.readers.size() == 1 && n.readers[0] == 1 && reader >= 0 &&
                   plan.nodes[size_t(reader)].source->spec->kind == NodeKind::pixel;
    if (fusable) {
      n.group = plan.nodes[size_t(reader)].group;
    } else {
      n.group = int(groups.size());
      groups.emplace_back();
    }
    groups[size_t(n.group)].push_back(int(q));
  }
  for (size_t p = 0; p < plan.nodes.size(); ++p) {
    const PlanNode& n = plan.nodes[p];
    if (n.group < 0) {
      plan.steps.push_back(PlanStep{{int(p)}});
    } else if (groups[size_t(n.group)].front() == int(p)) {  // the root: the group's last node
      std::vector<int> members = groups[size_t(n.group)];
      std::sort(members.begin(), members.end());
      plan.steps.push_back(PlanStep{members});
    }
  }

  if (options.memory_limit_bytes > 0) {
    const MemoryEstimate estimate = estimate_memory(plan);
    const int frames_at_once = std::max(1, options.frames_at_once);
    if (estimate.peak_bytes > options.memory_limit_bytes / size_t(frames_at_once)) {
      std::string held;
      for (const auto& [p, bytes] : estimate.held_at_peak)
        held += (held.empty() ? "'" : ", '") + plan.nodes[size_t(p)].source->id + "' " +
                describe_bytes(bytes);
      std::string message = "frame " + std::to_string(frame) + " holds up to " +
                            describe_bytes(estimate.peak_bytes) +
                            " of images at once (the outputs of " + held + ")";
      if (frames_at_once > 1)
        message += ", " + describe_bytes(estimate.peak_bytes * size_t(frames_at_once)) + " for " +
                   std::to_string(frames_at_once) + " frames at once";
      message += ": over the memory limit of " + describe_bytes(options.memory_limit_bytes);
      report(Severity::error, "memory-limit", std::move(message), {graph.file},
             "raise --memory-limit (its default is 80% of the machine's memory, or of the "
             "job's cgroup limit), compute fewer frames at once, or make the images smaller",
             ExitCode::usage);
      return false;
    }
  }
  return true;
}

namespace {

// Every node output's hash; and per proxied source, in `full_size`, its outputs' at full size
// (what a plan without a proxy keys them by, so the two share a source's file read).
std::vector<std::vector<uint64_t>> hash_outputs(const Plan& plan,
                                                std::vector<std::vector<uint64_t>>* full_size) {
  std::vector<std::vector<uint64_t>> hashes(plan.nodes.size());
  if (full_size) full_size->assign(plan.nodes.size(), {});
  for (size_t p = 0; p < plan.nodes.size(); ++p) {
    const PlanNode& n = plan.nodes[p];
    Hasher h;
    h.text(n.source->type).text(n.source->params.dump()).value(int(n.black));
    n.node->hash_extra(h);
    for (const auto& in : n.inputs)
      h.value(in.node < 0 ? uint64_t(0) : hashes[size_t(in.node)][size_t(in.port)]);
    // A node of a proxy plan runs with its pixel parameters divided (a source at full size).
    const bool proxied_source = !n.full_formats.empty();
    if (plan.proxy > 1 && !proxied_source) h.text("proxy").value(plan.proxy);
    const uint64_t node_hash = h.digest();
    for (size_t o = 0; o < n.output_formats.size(); ++o) {
      Hasher out;
      out.value(node_hash).value(uint64_t(o));
      const ImageFormat& f = proxied_source ? n.full_formats[o] : n.output_formats[o];
      out.value(f.width).value(f.height);
      for (const auto& c : f.channels) out.text(c);
      uint64_t hash = out.digest();
      if (proxied_source) {
        if (full_size) (*full_size)[p].push_back(hash);
        hash = Hasher().value(hash).text("proxy").value(plan.proxy).digest();
      }
      hashes[p].push_back(hash);
    }
  }
  return hashes;
}

}  // namespace

std::vector<std::vector<uint64_t>> output_hashes(const Plan& plan) {
  return hash_outputs(plan, nullptr);
}

std::shared_ptr<const Image> Cache::find(uint64_t hash) {
  std::lock_guard lock(mutex_);
  auto it = index_.find(hash);
  if (it == index_.end()) return nullptr;
  entries_.splice(entries_.begin(), entries_, it->second);
  ++hits_;
  return it->second->image;
}

void Cache::insert(uint64_t hash, std::shared_ptr<const Image> image) {
  size_t bytes = 0;
  for (const auto& c : image->channels())
    bytes += size_t(c.plane.stride()) * size_t(c.plane.height()) * sizeof(float);
  std::lock_guard lock(mutex_);
  if (bytes > budget_ || (kept_ && !kept_->count(hash))) return;
  if (auto old = index_.find(hash); old != index_.end()) {
    // The same output again, for another region: the newer one replaces it.
    bytes_ -= old->second->bytes;
    entries_.erase(old->second);
    index_.erase(old);
  }
  entries_.push_front(Entry{hash, std::move(image), bytes});
  index_[hash] = entries_.begin();
  bytes_ += bytes;
  evict_over_budget();
}

void Cache::set_budget(size_t budget_bytes) {
  std::lock_guard lock(mutex_);
  budget_ = budget_bytes;
  evict_over_budget();
}

void Cache::evict_over_budget() {
  while (bytes_ > budget_) {
    bytes_ -= entries_.back().bytes;
    index_.erase(entries_.back().hash);
    entries_.pop_back();
  }
}

void Cache::erase(uint64_t hash) {
  std::lock_guard lock(mutex_);
  if (auto it = index_.find(hash); it != index_.end()) {
    bytes_ -= it->second->bytes;
    entries_.erase(it->second);
    index_.erase(it);
  }
}

void Cache::clear() {
  std::lock_guard lock(mutex_);
  entries_.clear();
  index_.clear();
  bytes_ = 0;
}

void Cache::keep_only(std::unordered_set<uint64_t> hashes) {
  std::lock_guard lock(mutex_);
  kept_ = std::move(hashes);
  for (auto it = entries_.begin(); it != entries_.end();) {
    if (kept_->count(it->hash)) {
      ++it;
      continue;
    }
    bytes_ -= it->bytes;
    index_.erase(it->hash);
    it = entries_.erase(it);
  }
}

size_t Cache::bytes() const {
  std::lock_guard lock(mutex_);
  return bytes_;
}

namespace {

Region display_of(const ImageFormat& format) {
  return Region::of_size(format.width, format.height);
}

// Which step computes each node, what a step reads from the others and what it makes: the
// bookkeeping run_plan schedules by and estimate_memory counts with.
struct StepLayout {
  StepLayout(const Plan& of, const std::vector<PlanStep>& steps) : plan(of) {
    step_of.assign(plan.nodes.size(), -1);
    for (size_t s = 0; s < steps.size(); ++s)
      for (int p : steps[s].nodes) step_of[size_t(p)] = int(s);
  }
  NodeKind kind_of(int p) const { return plan.nodes[size_t(p)].source->spec->kind; }
  // The region a step's root produces: sources always make their whole frame.
  Region produced_region(int root, const std::vector<Region>& regions) const {
    const PlanNode& n = plan.nodes[size_t(root)];
    return kind_of(root) == NodeKind::source ? display_of(n.output_formats.front())
                                             : regions[size_t(root)];
  }
  // Outputs a step materialises: the root's read ports (and `extra`'s, a request's).
  std::vector<std::pair<int, int>> outputs(const PlanStep& step,
                                           const Request* extra = nullptr) const {
    std::vector<std::pair<int, int>> result;
    const int root = step.nodes.back();
    const PlanNode& n = plan.nodes[size_t(root)];
    for (size_t o = 0; o < n.readers.size(); ++o)
      if (n.readers[o] > 0 || (extra && extra->node == root && extra->port == int(o)))
        result.emplace_back(root, int(o));
    return result;
  }
  // Inputs a step reads from outside itself, once per reading edge.
  std::vector<std::pair<int, int>> inputs(const PlanStep& step) const {
    std::vector<std::pair<int, int>> result;
    for (int p : step.nodes)
      for (const auto& in : plan.nodes[size_t(p)].inputs)
        if (in.node >= 0 && step_of[size_t(in.node)] != step_of[size_t(p)])
          result.emplace_back(in.node, in.port);
    return result;
  }

  const Plan& plan;
  std::vector<int> step_of;
};

// The region with its first column rounded down to a multiple of kRowAlignFloats, so rows of
// every image the engine makes start SIMD-aligned in display coordinates.
Region aligned(Region r) {
  if (r.empty()) return {};
  r.x0 = r.x0 >= 0 ? r.x0 / kRowAlignFloats * kRowAlignFloats
                   : -((-r.x0 + kRowAlignFloats - 1) / kRowAlignFloats) * kRowAlignFloats;
  return r;
}

// An image whose data window is `data` can be read over `region` by row pointers that stay
// SIMD-aligned: it holds the region, and the region starts a whole number of vectors in.
void check_readable(const Region& data, const Region& region) {
  if (!data.contains(region) || (region.x0 - data.x0) % kRowAlignFloats != 0)
    throw std::logic_error("engine: an input's data window does not hold what its reader needs");
}

// What a stencil reads of an input to produce `region`: the region grown by its halo, clipped
// to the input's frame (the stencil's own edge rule applies there), aligned.
Region stencil_window(const PlanNode& n, const Region& region, const ImageFormat& input) {
  if (region.empty()) return {};
  const int halo = static_cast<const StencilNode&>(*n.node).halo_px();
  const Region grown{region.x0 - halo, region.y0 - halo, region.x1 + halo, region.y1 + halo};
  return aligned(grown.intersect(display_of(input)));
}

// Pixel steps, stencils and sources write every pixel of every output channel (their
// contracts in node.h), so their outputs need no zero fill; `written_whole` false gives
// zero-filled outputs.
std::shared_ptr<Image> allocate(const ImageFormat& format, const Region& window,
                                bool written_whole) {
  auto image = std::make_shared<Image>(format.width, format.height, window);
  for (const auto& c : format.channels)
    written_whole ? image->add_uninitialized_channel(c) : image->add_channel(c);
  return image;
}

// `window` of `image` as an image of its own: planes that view the image's (no copy), valid
// while the image lives.
std::shared_ptr<const Image> window_of(const std::shared_ptr<const Image>& image,
                                       const Region& window) {
  const Region& data = image->data_window();
  if (data == window) return image;
  check_readable(data, window);
  auto view = std::make_shared<Image>(image->width(), image->height(), window);
  for (const auto& c : image->channels())
    view->channels().push_back(
        {c.name, window.empty() ? Plane()
                                : Plane::view(c.plane, window.x0 - data.x0, window.y0 - data.y0,
                                              window.width(), window.height())});
  view->metadata() = image->metadata();
  return view;
}

// Runs a fused chain row by row over the output's data window: leaves read the images they
// link to (whose data windows hold it), inner links live in scratch rows.
void run_pixel_step(const Plan& plan, const PlanStep& step,
                    const std::map<std::pair<int, int>, std::shared_ptr<const Image>>& materialized,
                    Image& out) {
  const Region region = out.data_window();
  const int width = region.width();
  const int root = step.nodes.back();
  for (int p : step.nodes)
    for (const auto& in : plan.nodes[size_t(p)].inputs) {
      auto image = materialized.find({in.node, in.port});
      if (image == materialized.end()) continue;  // unlinked, or inside the step
      check_readable(image->second->data_window(), region);
    }
  parallel_rows(region.y0, region.y1, kDefaultRowsPerTask, [&](int y0, int y1) {
    struct External {
      size_t port, channel;
      const Plane* plane;
      Region data;  // the plane's data window
    };
    struct Member {
      std::vector<std::vector<const float*>> port_channels;
      std::vector<const float* const*> ports;
      std::vector<float*> outputs;
      std::vector<External> external;
      Plane scratch;  // one row per output channel (not for the root)
    };
    std::vector<Member> members(step.nodes.size());
    std::map<int, size_t> member_of;
    for (size_t m = 0; m < step.nodes.size(); ++m) member_of[step.nodes[m]] = m;
    for (size_t m = 0; m < step.nodes.size(); ++m) {
      const PlanNode& n = plan.nodes[size_t(step.nodes[m])];
      Member& member = members[m];
      size_t out_channels = n.output_formats[0].channels.size();
      if (step.nodes[m] != root) {
        member.scratch = Plane(width, int(out_channels));
        for (size_t c = 0; c < out_channels; ++c)
          member.outputs.push_back(member.scratch.row(int(c)));
      } else {
        member.outputs.resize(out_channels);
      }
      member.port_channels.resize(n.inputs.size());
      for (size_t i = 0; i < n.inputs.size(); ++i) {
        const PlanInput& in = n.inputs[i];
        if (in.node < 0) continue;
        auto inner = member_of.find(in.node);
        if (inner != member_of.end()) {
          for (float* row : members[inner->second].outputs) member.port_channels[i].push_back(row);
        } else {
          const Image& image = *materialized.at({in.node, in.port});
          for (const auto& c : image.channels()) {
            member.external.push_back(
                External{i, member.port_channels[i].size(), &c.plane, image.data_window()});
            member.port_channels[i].push_back(nullptr);
          }
        }
      }
      for (auto& channels : member.port_channels)
        member.ports.push_back(channels.empty() ? nullptr : channels.data());
    }
    Member& root_member = members.back();
    for (int y = y0; y < y1; ++y) {
      for (size_t c = 0; c < root_member.outputs.size(); ++c)
        root_member.outputs[c] = out.channels()[c].plane.row(y - region.y0);
      for (size_t m = 0; m < members.size(); ++m) {
        Member& member = members[m];
        for (const auto& e : member.external)
          member.port_channels[e.port][e.channel] =
              e.plane->row(y - e.data.y0) + (region.x0 - e.data.x0);
        static_cast<const PixelNode&>(*plan.nodes[size_t(step.nodes[m])].node)
            .process_row(RowArgs{member.ports.data(), member.outputs.data(), width, y, region.x0});
      }
    }
  });
}

// A source's or sink's one call.
void run_whole(const Node& node, const RunArgs& args) {
  if (node.kind() == NodeKind::source) {
    static_cast<const SourceNode&>(node).run(args);
  } else {
    static_cast<const SinkNode&>(node).run(args);
  }
}

[[noreturn]] void rethrow_for_node(const GraphNode& g, int frame) {
  try {
    throw;
  } catch (const Failure& f) {
    Diagnostic d = f.diagnostic();
    d.message = node_name(g) + ", frame " + std::to_string(frame) + ": " + d.message;
    throw Failure(d, f.exit_code());
  } catch (const std::bad_alloc&) {
    throw Failure(Diagnostic{Severity::error,
                             "out-of-memory",
                             node_name(g) + ", frame " + std::to_string(frame) + ": out of memory",
                             {},
                             "lower --parallel-frames or the cache budget"},
                  ExitCode::frame_failed);
  } catch (const std::exception& e) {
    throw Failure(Diagnostic{Severity::error,
                             "node-failed",
                             node_name(g) + ", frame " + std::to_string(frame) + ": " + e.what(),
                             {},
                             {}},
                  ExitCode::frame_failed);
  }
}

// The fused step that holds `node` cut down to `node` and what it reads inside the step, so
// `node` is its root and its output is materialised (a viewer looking inside a chain).
PlanStep chain_up_to(const Plan& plan, const PlanStep& step, int node) {
  std::vector<bool> wanted(plan.nodes.size(), false);
  wanted[size_t(node)] = true;
  PlanStep cut;
  for (auto it = step.nodes.rbegin(); it != step.nodes.rend(); ++it) {
    if (!wanted[size_t(*it)]) continue;
    cut.nodes.push_back(*it);
    for (const auto& in : plan.nodes[size_t(*it)].inputs)
      if (in.node >= 0) wanted[size_t(in.node)] = true;
  }
  std::reverse(cut.nodes.begin(), cut.nodes.end());
  return cut;
}

}  // namespace

// What one run of a plan knows between its steps: execute() (target null: every sink, whole
// frames), evaluate() (one output, a region) and FrameExecution (execute() in phases).
struct PlanRun {
  PlanRun(const Plan& plan, Cache& cache, RunStats& stats, const Request* target);
  // Runs, in order, the needed uncached steps whose root is of one of `kinds`.
  void run_steps(std::initializer_list<NodeKind> kinds);
  void run_step(size_t s);
  // A source of a proxy plan: its outputs at full size (from the cache, or by running it with
  // `args`, whose outputs are then replaced), sampled down into `produced`.
  using Produced = std::vector<std::pair<std::pair<int, int>, std::shared_ptr<Image>>>;
  void run_proxied_source(int p, RunArgs& args, Produced& produced);

  const Plan& plan;
  Cache& cache;
  RunStats& stats;
  const Request* target;  // null: every sink; else evaluate()'s request, which outlives the run
  std::vector<PlanStep> steps;
  StepLayout layout;
  std::vector<std::vector<uint64_t>> full_size_hashes;  // a proxy's sources' (hash_outputs)
  std::vector<std::vector<uint64_t>> hashes;
  std::vector<Region> regions;
  std::map<std::pair<int, int>, std::shared_ptr<const Image>> materialized;
  std::vector<bool> cached, needed;
  // Readers still to come, so buffers go as soon as their last reader has run.
  std::map<std::pair<int, int>, int> pending;
};

namespace {

constexpr std::initializer_list<NodeKind> kEveryKind = {NodeKind::source, NodeKind::pixel,
                                                        NodeKind::stencil, NodeKind::sink};

std::vector<PlanStep> steps_for(const Plan& plan, const Request* target) {
  std::vector<PlanStep> steps = plan.steps;
  if (target) {
    if (target->node < 0 || size_t(target->node) >= plan.nodes.size() || target->port < 0 ||
        size_t(target->port) >= plan.nodes[size_t(target->node)].output_formats.size())
      throw std::invalid_argument("evaluate: no such node output in the plan");
    for (PlanStep& step : steps)
      if (step.nodes.back() != target->node &&
          std::find(step.nodes.begin(), step.nodes.end(), target->node) != step.nodes.end())
        step = chain_up_to(plan, step, target->node);
  }
  return steps;
}

}  // namespace

PlanRun::PlanRun(const Plan& of, Cache& with, RunStats& into, const Request* request)
    : plan(of),
      cache(with),
      stats(into),
      target(request),
      steps(steps_for(of, request)),
      layout(of, steps),
      hashes(hash_outputs(of, &full_size_hashes)),
      regions(request ? requested_regions(of, {*request}) : requested_regions(of, {})),
      cached(steps.size(), false),
      needed(steps.size(), false) {
  if (!target && plan.proxy > 1)
    throw std::logic_error(
        "engine: a proxy plan only serves evaluate(): its sinks would write "
        "the proxy");
  if (stats.nodes.size() != plan.nodes.size()) {
    stats.nodes.assign(plan.nodes.size(), {});
    for (size_t p = 0; p < plan.nodes.size(); ++p) {
      stats.nodes[p].id = plan.nodes[p].source->id;
      stats.nodes[p].type = plan.nodes[p].source->type;
    }
  }
  for (size_t s = 0; s < steps.size(); ++s) {
    const PlanStep& step = steps[s];
    if (layout.kind_of(step.nodes.back()) == NodeKind::sink) continue;
    bool all = true;
    std::vector<std::pair<std::pair<int, int>, std::shared_ptr<const Image>>> found;
    for (auto out : layout.outputs(step, target)) {
      auto image = cache.find(hashes[size_t(out.first)][size_t(out.second)]);
      // A cached image made for a smaller region does not serve a larger one.
      if (!image || !image->data_window().contains(regions[size_t(out.first)])) {
        all = false;
        break;
      }
      found.emplace_back(out, std::move(image));
    }
    if (all) {
      cached[s] = true;
      for (auto& [key, image] : found) materialized[key] = std::move(image);
    }
  }
  // Demand: the sinks (or the request), and what uncached needed steps read.
  const std::vector<int>& step_of = layout.step_of;
  if (target) needed[size_t(step_of[size_t(target->node)])] = true;
  for (size_t s = steps.size(); s-- > 0;) {
    const PlanStep& step = steps[s];
    if (!target && layout.kind_of(step.nodes.back()) == NodeKind::sink) needed[s] = true;
    if (!needed[s] || cached[s]) continue;
    for (auto in : layout.inputs(step)) needed[size_t(step_of[size_t(in.first)])] = true;
  }
  for (size_t s = 0; s < steps.size(); ++s)
    if (needed[s] && !cached[s])
      for (auto in : layout.inputs(steps[s])) ++pending[in];
}

void PlanRun::run_steps(std::initializer_list<NodeKind> kinds) {
  auto started = Clock::now();
  for (size_t s = 0; s < steps.size(); ++s)
    if (std::find(kinds.begin(), kinds.end(), layout.kind_of(steps[s].nodes.back())) != kinds.end())
      run_step(s);
  stats.seconds += std::chrono::duration<double>(Clock::now() - started).count();
}

void PlanRun::run_step(size_t s) {
  const PlanStep& step = steps[s];
  if (cached[s]) {
    // A hit only where the output was wanted: what the request does not reach stays idle.
    if (needed[s])
      for (int p : step.nodes) ++stats.nodes[size_t(p)].cache_hits;
    return;
  }
  if (!needed[s]) return;
  const int root_index = step.nodes.back();
  const PlanNode& root = plan.nodes[size_t(root_index)];
  const NodeKind kind = layout.kind_of(root_index);
  const Region region = layout.produced_region(root_index, regions);
  auto step_started = Clock::now();
  for (int p : step.nodes) {
    const PlanNode& n = plan.nodes[size_t(p)];
    if (n.prepared) continue;
    try {
      n.node->prepare();
    } catch (...) {
      rethrow_for_node(*n.source, plan.frame);
    }
    n.prepared = true;
  }
  Produced produced;
  std::vector<NodeProblem> warnings;
  try {
    if (kind == NodeKind::pixel) {
      auto out = allocate(root.output_formats[0], region, true);
      run_pixel_step(plan, step, materialized, *out);
      produced.emplace_back(std::pair{root_index, 0}, out);
    } else {
      RunArgs args;
      args.frame = plan.frame;
      args.warnings = &warnings;
      std::vector<std::shared_ptr<const Image>> windows;  // keep the input views alive
      for (const auto& in : root.inputs) {
        if (in.node < 0) {
          args.inputs.push_back(nullptr);
          continue;
        }
        const auto& image = materialized.at({in.node, in.port});
        const ImageFormat& format = plan.nodes[size_t(in.node)].output_formats[size_t(in.port)];
        windows.push_back(window_of(image, kind == NodeKind::stencil
                                               ? stencil_window(root, region, format)
                                               : display_of(format)));
        args.inputs.push_back(windows.back().get());
      }
      // Sources and stencils write their outputs whole (SourceNode, StencilNode), so only a
      // black source needs them clear.
      const bool written_whole =
          (kind == NodeKind::source || kind == NodeKind::stencil) && !root.black;
      // A proxied source's outputs are made by run_proxied_source.
      const bool proxied = !root.full_formats.empty() && !root.black;
      for (auto out : layout.outputs(step, target)) {
        args.outputs.resize(size_t(out.second), nullptr);
        auto image = proxied
                         ? nullptr
                         : allocate(root.output_formats[size_t(out.second)], region, written_whole);
        args.outputs.push_back(image.get());
        produced.emplace_back(out, image);
      }
      args.outputs.resize(root.output_formats.size(), nullptr);
      if (root.black) {
        // --missing-frame black: the outputs stay as allocated, zero.
      } else if (proxied) {
        run_proxied_source(root_index, args, produced);
      } else if (kind == NodeKind::stencil) {
        std::array<std::atomic<int64_t>, RunArgs::kTallies> tallies{};
        args.tallies = tallies.data();
        const auto& stencil = static_cast<const StencilNode&>(*root.node);
        parallel_rows(region.y0, region.y1, kDefaultRowsPerTask,
                      [&](int y0, int y1) { stencil.run_rows(args, y0, y1); });
        stencil.finish_rows(args);
      } else {
        run_whole(*root.node, args);
      }
    }
  } catch (...) {
    rethrow_for_node(*root.source, plan.frame);
  }
  for (auto& w : warnings)
    stats.warnings.push_back(Diagnostic{
        Severity::warning,
        std::move(w.code),
        node_name(*root.source) + ", frame " + std::to_string(plan.frame) + ": " + w.message,
        {},
        std::move(w.hint)});
  double seconds = std::chrono::duration<double>(Clock::now() - step_started).count();
  for (int p : step.nodes) {
    NodeStats& ns = stats.nodes[size_t(p)];
    ++ns.executions;
    ns.seconds += seconds / double(step.nodes.size());
    ns.pixels += kind == NodeKind::sink ? int64_t(plan.width) * plan.height : region.pixel_count();
  }
  for (auto& [key, image] : produced) {
    cache.insert(hashes[size_t(key.first)][size_t(key.second)], image);
    materialized[key] = std::move(image);
  }
  for (auto in : layout.inputs(step))
    if (--pending[in] == 0) materialized.erase(in);
}

void PlanRun::run_proxied_source(int p, RunArgs& args, Produced& produced) {
  const PlanNode& n = plan.nodes[size_t(p)];
  const auto& source = static_cast<const SourceNode&>(*n.node);
  std::vector<std::shared_ptr<const Image>> full(n.output_formats.size());
  bool cached_whole = true;
  for (const auto& [key, image] : produced)
    if (!(full[size_t(key.second)] = cache.find(full_size_hashes[size_t(p)][size_t(key.second)])))
      cached_whole = false;
  if (!cached_whole) {
    std::vector<std::shared_ptr<Image>> made;
    for (auto& [key, image] : produced) {
      const ImageFormat& format = n.full_formats[size_t(key.second)];
      made.push_back(allocate(format, display_of(format), true));
      args.outputs[size_t(key.second)] = made.back().get();
    }
    run_whole(source, args);
    for (size_t i = 0; i < produced.size(); ++i) {
      const int port = produced[i].first.second;
      cache.insert(full_size_hashes[size_t(p)][size_t(port)], made[i]);
      full[size_t(port)] = std::move(made[i]);
    }
  }
  for (auto& [key, image] : produced) {
    const int port = key.second;
    image = sample_down(*full[size_t(port)], plan.proxy, [&](const std::string& channel) {
      return source.proxy_sample(port, channel);
    });
  }
}

std::vector<Region> requested_regions(const Plan& plan, const std::vector<Request>& requests) {
  std::vector<Region> regions(plan.nodes.size());
  for (const auto& r : requests) {
    const PlanNode& n = plan.nodes.at(size_t(r.node));
    regions[size_t(r.node)] = regions[size_t(r.node)].bounding(
        aligned(r.region.intersect(display_of(n.output_formats.at(size_t(r.port))))));
  }
  // Readers come after their producers in the plan: walk it backwards.
  for (size_t p = plan.nodes.size(); p-- > 0;) {
    const PlanNode& n = plan.nodes[p];
    const NodeKind kind = n.source->spec->kind;
    if (kind == NodeKind::sink && !requests.empty()) continue;  // only the request runs
    for (const auto& in : n.inputs) {
      if (in.node < 0) continue;
      const ImageFormat& format = plan.nodes[size_t(in.node)].output_formats[size_t(in.port)];
      Region need;
      if (kind == NodeKind::sink) {
        need = display_of(format);  // a sink reads whole frames
      } else if (kind == NodeKind::stencil) {
        need = stencil_window(n, regions[p], format);
      } else {
        need = regions[p];  // a pixel node reads what it writes
      }
      regions[size_t(in.node)] = regions[size_t(in.node)].bounding(need);
    }
  }
  return regions;
}

MemoryEstimate estimate_memory(const Plan& plan) {
  const StepLayout layout(plan, plan.steps);
  const std::vector<Region> regions = requested_regions(plan, {});
  // Readers still to come of each output, as run_plan counts them with an empty cache.
  std::map<std::pair<int, int>, int> pending;
  for (const PlanStep& step : plan.steps)
    for (auto in : layout.inputs(step)) ++pending[in];
  MemoryEstimate estimate;
  std::vector<std::pair<int, size_t>> held;  // per step root, its outputs' bytes
  size_t live = 0;
  auto output_bytes = [&](std::pair<int, int> out) {
    // Rows padded as Plane pads them.
    const Region r = layout.produced_region(out.first, regions);
    const ImageFormat& f = plan.nodes[size_t(out.first)].output_formats[size_t(out.second)];
    const size_t row =
        (size_t(std::max(0, r.width())) + kRowAlignFloats - 1) / kRowAlignFloats * kRowAlignFloats;
    return row * size_t(std::max(0, r.height())) * f.channels.size() * sizeof(float);
  };
  std::set<std::pair<int, int>> sink_inputs;
  for (const PlanStep& step : plan.steps) {
    const int root = step.nodes.back();
    if (layout.kind_of(root) != NodeKind::sink) {
      size_t bytes = 0;
      for (auto out : layout.outputs(step)) bytes += output_bytes(out);
      if (bytes > 0) held.emplace_back(root, bytes);
      live += bytes;
      if (layout.kind_of(root) == NodeKind::source) estimate.source_bytes += bytes;
    } else {
      for (auto in : layout.inputs(step))
        if (sink_inputs.insert(in).second) estimate.sink_input_bytes += output_bytes(in);
    }
    if (live > estimate.peak_bytes) {
      estimate.peak_bytes = live;
      estimate.held_at_peak = held;
    }
    for (auto in : layout.inputs(step)) {
      if (--pending[in] > 0) continue;
      auto it = std::find_if(held.begin(), held.end(),
                             [&](const auto& h) { return h.first == in.first; });
      const size_t bytes = output_bytes(in);
      live -= bytes;
      it->second -= bytes;
      if (it->second == 0) held.erase(it);
    }
  }
  return estimate;
}

void execute(const Plan& plan, Cache& cache, RunStats& stats) {
  PlanRun(plan, cache, stats, nullptr).run_steps(kEveryKind);
}

std::shared_ptr<const Image> evaluate(const Plan& plan, Cache& cache, RunStats& stats,
                                      const Request& request) {
  PlanRun run(plan, cache, stats, &request);
  run.run_steps(kEveryKind);
  return run.materialized.at({request.node, request.port});
}

FrameExecution::FrameExecution(const Plan& plan, Cache& cache, RunStats& stats)
    : run_(std::make_unique<PlanRun>(plan, cache, stats, nullptr)) {}

FrameExecution::~FrameExecution() = default;

void FrameExecution::run(Phase phase) {
  if (phase != next_)
    throw std::logic_error("FrameExecution: phases run once each, sources, compute, sinks");
  switch (phase) {
    case Phase::sources:
      run_->run_steps({NodeKind::source});
      next_ = Phase::compute;
      break;
    case Phase::compute:
      run_->run_steps({NodeKind::pixel, NodeKind::stencil});
      next_ = Phase::sinks;
      break;
    case Phase::sinks:
      run_->run_steps({NodeKind::sink});
      next_ = Phase::done;
      break;
    case Phase::done:
      break;
  }
}

}  // namespace inkpass::graph
