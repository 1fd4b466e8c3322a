#include "view/session.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "core/shell_words.h"
#include "graph/graph_edit.h"
#include "graph/proxy.h"
#include "io/atomic_file.h"
#include "io/checked_file.h"
#include "io/frames.h"
#include "nodes/all_nodes.h"

namespace inkpass::view {

namespace {

std::optional<std::string> read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  std::ostringstream s;
  s << in.rdbuf();
  if (in.bad()) return std::nullopt;
  return s.str();
}

// The scales the engine computes a zoomed-out view at: steps of at most 1.5x, so a view
// computes at most 1.5 times as many pixels a side as it shows (2.25 in all), and few enough
// that zooming about reuses what one of them has cached.
constexpr std::array<double, 7> kProxies = {1, 1.5, 2, 3, 4, 6, 8};

// Longer than any file system's modification-time granularity that matters here (ext4's
// coarse clock: a few ms; FAT: 2 s).
constexpr std::chrono::seconds kTimestampTick{3};

Json finite_or_null(double v) {
  return std::isfinite(v) ? Json(v) : Json(nullptr);
}

std::vector<Diagnostic> errors_of(const std::vector<Diagnostic>& diagnostics) {
  std::vector<Diagnostic> errors;
  for (const auto& d : diagnostics)
    if (d.severity == Severity::error) errors.push_back(d);
  return errors;
}

Diagnostic error(std::string code, std::string message, std::string hint = {}) {
  return {Severity::error, std::move(code), std::move(message), {}, std::move(hint)};
}

}  // namespace

std::string Session::ParamEdit::text() const {
  return node + "." + param + "=" + value.dump();
}

Session::Session(SessionOptions options)
    : options_(std::move(options)), cache_(options_.cache_bytes) {
  for (const auto& s : options_.set) {
    graph::ParamOverride o = graph::parse_param_override(s);
    edits_.push_back({o.node, o.param, o.value, std::filesystem::current_path().string()});
  }
  if (!options_.frames.empty()) io::parse_frame_spec(options_.frames);  // throws when bad
  std::lock_guard lock(mutex_);
  load_locked();  // compiles the first frame
}

bool Session::load_text_with(const std::vector<ParamEdit>& edits, graph::Graph& graph,
                             std::vector<Diagnostic>& diagnostics) const {
  std::vector<graph::ParamOverride> overrides;
  for (const auto& e : edits) overrides.push_back({e.node, e.param, e.value, e.text(), e.base_dir});
  return graph::load_graph_text(text_, options_.graph_path, nodes::registry(), overrides, graph,
                                diagnostics);
}

void Session::load_locked() {
  ++version_;
  load_diagnostics_.clear();
  std::error_code ec;
  mtime_ = std::filesystem::last_write_time(options_.graph_path, ec);
  size_ = std::filesystem::file_size(options_.graph_path, ec);
  auto text = read_text(options_.graph_path);
  graph_ = std::make_unique<graph::Graph>();
  proxy_plan_.reset();
  proxy_failed_.clear();
  plan_.reset();
  plan_ok_ = false;
  if (!text) {
    // load_graph names the problem as `validate` does (graph-unreadable).
    graph_ok_ =
        graph::load_graph(options_.graph_path, nodes::registry(), {}, *graph_, load_diagnostics_);
    return;
  }
  text_ = std::move(*text);
  // The edits that still load on top of the file, in the order they were made.
  std::vector<ParamEdit> kept;
  std::vector<Diagnostic> dropped;
  std::vector<Diagnostic> diagnostics;
  graph_ok_ = load_text_with(kept, *graph_, diagnostics);
  if (graph_ok_) {
    for (const auto& e : edits_) {
      std::vector<ParamEdit> trial = kept;
      trial.push_back(e);
      graph::Graph g;
      std::vector<Diagnostic> d;
      if (load_text_with(trial, g, d)) {
        kept = std::move(trial);
        *graph_ = std::move(g);
        diagnostics = std::move(d);
      } else {
        Diagnostic w = errors_of(d).front();
        w.severity = Severity::warning;
        w.code = "view-edit-dropped";
        w.message = "the edit " + e.text() + " no longer applies to the file and was dropped: " +
                    errors_of(d).front().message;
        dropped.push_back(w);
      }
    }
    edits_ = std::move(kept);
  }
  load_diagnostics_ = std::move(diagnostics);
  load_diagnostics_.insert(load_diagnostics_.end(), dropped.begin(), dropped.end());
  for (auto it = position_edits_.begin(); it != position_edits_.end();)
    it = graph_->find(it->first) ? std::next(it) : position_edits_.erase(it);

  frames_ = {1};
  if (graph_ok_) {
    try {
      if (!options_.frames.empty())
        frames_ = io::parse_frame_spec(options_.frames);
      else if (graph_->frames)
        frames_ = io::parse_frame_spec(*graph_->frames);
    } catch (const Failure& f) {
      load_diagnostics_.push_back(f.diagnostic());
      graph_ok_ = false;
    }
  }
  if (std::find(frames_.begin(), frames_.end(), frame_) == frames_.end()) frame_ = frames_.front();
  compile_locked();
}

bool Session::compile_graph_locked(const graph::Graph& graph, graph::Plan& plan,
                                   std::vector<Diagnostic>& diagnostics, double proxy) const {
  graph::CompileOptions options;
  options.frames = frames_;
  options.fuse = options_.fuse;
  options.memory_limit_bytes = options_.memory_limit_bytes;
  options.proxy = proxy;
  ExitCode code = ExitCode::ok;
  return graph::compile(graph, frame_, options, plan, diagnostics, code);
}

void Session::compile_locked() {
  auto plan = std::make_unique<graph::Plan>();
  std::vector<Diagnostic> diagnostics;
  const bool ok = graph_ok_ && compile_graph_locked(*graph_, *plan, diagnostics);
  adopt_plan_locked(std::move(plan), ok, std::move(diagnostics));
}

const graph::Plan* Session::proxy_plan_locked(double proxy) {
  if (proxy_plan_ && proxy_plan_->proxy == proxy) return proxy_plan_.get();
  if (proxy_failed_.count(proxy)) return nullptr;
  auto compiled = std::make_unique<graph::Plan>();
  std::vector<Diagnostic> diagnostics;
  if (!compile_graph_locked(*graph_, *compiled, diagnostics, proxy) ||
      compiled->nodes.size() != plan_->nodes.size()) {
    proxy_failed_.insert(proxy);
    return nullptr;
  }
  proxy_plan_ = std::move(compiled);
  return proxy_plan_.get();
}

std::vector<std::vector<uint64_t>> Session::all_output_hashes_locked() const {
  if (!plan_ok_) return {};
  std::vector<std::vector<uint64_t>> hashes = graph::output_hashes(*plan_);
  if (proxy_plan_)
    for (auto& ports : graph::output_hashes(*proxy_plan_)) hashes.push_back(std::move(ports));
  return hashes;
}

void Session::adopt_plan_locked(std::unique_ptr<graph::Plan> plan, bool ok,
                                std::vector<Diagnostic> diagnostics) {
  // They point into the graph the old plan was compiled from.
  proxy_plan_.reset();
  proxy_failed_.clear();
  plan_ = std::move(plan);
  plan_ok_ = ok;
  compile_diagnostics_ = std::move(diagnostics);
  run_diagnostics_.clear();
  plan_index_.clear();
  for (size_t p = 0; plan_ok_ && p < plan_->nodes.size(); ++p)
    plan_index_[plan_->nodes[p].source->id] = int(p);
}

uint64_t Session::version() const {
  std::lock_guard lock(mutex_);
  return version_;
}

int Session::plan_index_locked(const std::string& node) const {
  auto it = plan_index_.find(node);
  return it == plan_index_.end() ? -1 : it->second;
}

Json Session::diagnostic_json(const Diagnostic& d) const {
  Json j = {{"severity", to_string(d.severity)},
            {"code", d.code},
            {"message", d.message},
            {"hint", d.hint},
            {"file", d.where.file},
            {"line", d.where.line},
            {"column", d.where.column},
            {"node", nullptr},
            {"param", nullptr},
            {"text", d.format()}};
  // Which node (and parameter) the diagnostic belongs to: a --set names them; a file
  // position falls inside the node written last before it.
  const std::string set_prefix = "--set ";
  if (d.where.file.rfind(set_prefix, 0) == 0) {
    const std::string text = d.where.file.substr(set_prefix.size());
    const std::string target = text.substr(0, text.find('='));
    const size_t dot = target.find('.');
    if (dot != std::string::npos) {
      j["node"] = target.substr(0, dot);
      j["param"] = target.substr(dot + 1);
    }
    return j;
  }
  if (d.where.line <= 0 || !graph_) return j;
  const auto before = [](const SourceLocation& a, const SourceLocation& b) {
    return a.line < b.line || (a.line == b.line && a.column <= b.column);
  };
  const graph::GraphNode* owner = nullptr;
  for (const auto& n : graph_->nodes) {
    const SourceLocation at = graph_->where_node(n);
    if (at.line > 0 && before(at, d.where)) owner = &n;
  }
  if (owner == nullptr) return j;
  j["node"] = owner->id;
  for (const auto& p : owner->spec ? owner->spec->params : std::vector<graph::ParamSpec>{}) {
    const std::string pointer = graph::pointer_child(owner->pointer + "/params", p.name);
    if (!graph_->document.value_at.count(pointer)) continue;
    const SourceLocation at = graph_->where_param(*owner, p.name);
    if (at.line == d.where.line && at.column == d.where.column) j["param"] = p.name;
  }
  return j;
}

std::pair<std::string, std::string> Session::display_view_locked() const {
  // The first Write that converts for display: what the look is delivered through.
  if (graph_ok_)
    for (const auto& n : graph_->nodes)
      if (n.type == "Write" && !n.params.value("data", false))
        return {n.params.value("display", ""), n.params.value("view", "")};
  return {"", ""};
}

Json Session::state() const {
  std::lock_guard lock(mutex_);
  Json nodes = Json::array();
  if (graph_ok_) {
    for (const auto& n : graph_->nodes) {
      const graph::NodeSpec& spec = *n.spec;
      const int p = plan_ok_ ? plan_index_locked(n.id) : -1;
      Json position = nullptr;
      const Json& file_nodes = graph_->document.value["nodes"];
      if (auto it = position_edits_.find(n.id); it != position_edits_.end()) {
        position = it->second;
      } else if (file_nodes.contains(n.id) && file_nodes[n.id].contains("position")) {
        position = file_nodes[n.id]["position"];
      }
      Json inputs = Json::array();
      for (size_t i = 0; i < spec.inputs.size(); ++i) {
        Json from = nullptr;
        if (n.inputs[i]) {
          const graph::GraphNode* producer = graph_->find(n.inputs[i]->node);
          std::string port = n.inputs[i]->port;
          if (port.empty() && producer && !producer->spec->outputs.empty())
            port = producer->spec->outputs[0].name;
          from = {{"node", n.inputs[i]->node}, {"port", port}};
        }
        inputs.push_back({{"name", spec.inputs[i].name},
                          {"doc", spec.inputs[i].doc},
                          {"optional", spec.inputs[i].optional},
                          {"from", from}});
      }
      Json outputs = Json::array();
      for (size_t o = 0; o < spec.outputs.size(); ++o) {
        Json channels = Json::array();
        if (p >= 0) channels = plan_->nodes[size_t(p)].output_formats[o].channels;
        outputs.push_back(
            {{"name", spec.outputs[o].name}, {"doc", spec.outputs[o].doc}, {"channels", channels}});
      }
      Json params = Json::array();
      for (const auto& ps : spec.params) {
        const bool edited = std::any_of(edits_.begin(), edits_.end(), [&](const ParamEdit& e) {
          return e.node == n.id && e.param == ps.name;
        });
        // Specs leave min = max = 0 on parameters without a range (strings, choices).
        const bool ranged =
            !(ps.min == 0 && ps.max == 0) &&
            (ps.type == graph::ParamType::number || ps.type == graph::ParamType::integer ||
             ps.type == graph::ParamType::color);
        params.push_back({{"name", ps.name},
                          {"type", graph::to_string(ps.type)},
                          {"doc", ps.doc},
                          {"default", ps.default_value},
                          {"value", n.params.contains(ps.name) ? n.params[ps.name] : Json(nullptr)},
                          {"min", ranged ? finite_or_null(ps.min) : Json(nullptr)},
                          {"max", ranged ? finite_or_null(ps.max) : Json(nullptr)},
                          {"choices", ps.choices},
                          {"edited", edited}});
      }
      Json stats = {{"ms", 0.0}, {"state", "idle"}};
      if (auto it = runs_.find(n.id); it != runs_.end())
        stats = {{"ms", it->second.ms}, {"state", it->second.state}};
      nodes.push_back({{"id", n.id},
                       {"type", n.type},
                       {"kind", graph::to_string(spec.kind)},
                       {"category", spec.category},
                       {"doc", spec.doc},
                       {"position", position},
                       {"inputs", inputs},
                       {"outputs", outputs},
                       {"params", params},
                       {"stats", stats}});
    }
  }
  Json diagnostics = Json::array();
  for (const auto* list : {&load_diagnostics_, &compile_diagnostics_, &run_diagnostics_})
    for (const auto& d : *list) diagnostics.push_back(diagnostic_json(d));
  Json edits = Json::array();
  for (const auto& e : edits_)
    edits.push_back({{"node", e.node}, {"param", e.param}, {"value", e.value}});
  const auto [display, view] = display_view_locked();
  return {{"version", version_},
          {"file", options_.graph_path},
          {"frames", frames_},
          {"frame", frame_},
          {"width", plan_ok_ ? plan_->width : 0},
          {"height", plan_ok_ ? plan_->height : 0},
          {"nodes", nodes},
          {"diagnostics", diagnostics},
          {"dirty", !edits_.empty() || !position_edits_.empty()},
          {"edits", edits},
          {"command", command_locked()},
          {"display", display},
          {"view", view},
          {"proxy_scales", kProxies}};
}

Json Session::describe(const std::vector<Diagnostic>& diagnostics) const {
  std::lock_guard lock(mutex_);
  Json list = Json::array();
  for (const auto& d : diagnostics) list.push_back(diagnostic_json(d));
  return list;
}

std::string Session::command() const {
  std::lock_guard lock(mutex_);
  return command_locked();
}

std::string Session::command_locked() const {
  std::string command = "inkpass comp " + shell_quote(options_.graph_path);
  if (!options_.frames.empty()) command += " --frames " + shell_quote(options_.frames);
  // The command runs from this folder, as the graph's path in it does: a panel edit's path
  // (relative to the graph file) is given from here.
  const std::filesystem::path graph_folder =
      std::filesystem::path(options_.graph_path).parent_path();
  for (const auto& e : edits_) {
    ParamEdit shown = e;
    if (e.base_dir.empty()) shown.value = path_seen_from_locked(e, graph_folder);
    command += " --set " + shell_quote(shown.text());
  }
  return command;
}

Json Session::path_seen_from_locked(const ParamEdit& edit,
                                    const std::filesystem::path& folder) const {
  const graph::GraphNode* node = graph_ ? graph_->find(edit.node) : nullptr;
  const graph::ParamSpec* spec = node ? node->spec->find_param(edit.param) : nullptr;
  if (!spec || spec->type != graph::ParamType::path || !edit.value.is_string()) return edit.value;
  const std::filesystem::path path(edit.value.get<std::string>());
  if (path.empty() || path.is_absolute()) return edit.value;
  return (folder / path).lexically_normal().string();
}

EditResult Session::set_param(const std::string& node, const std::string& param,
                              const Json& value) {
  std::lock_guard lock(mutex_);
  if (!graph_ok_)
    return {false, {error("view-graph-invalid", "the graph has errors: fix the file first")}};
  std::vector<ParamEdit> edits = edits_;
  std::erase_if(edits, [&](const ParamEdit& e) { return e.node == node && e.param == param; });
  if (!value.is_null()) edits.push_back({node, param, value, {}});
  auto graph = std::make_unique<graph::Graph>();
  std::vector<Diagnostic> diagnostics;
  if (!load_text_with(edits, *graph, diagnostics)) return {false, errors_of(diagnostics)};
  auto plan = std::make_unique<graph::Plan>();
  std::vector<Diagnostic> compile_diagnostics;
  const bool ok = compile_graph_locked(*graph, *plan, compile_diagnostics);
  // An edit whose images would not fit is refused, and the last image stays (the process
  // would otherwise run out of memory with the session's unsaved edits in it).
  if (!ok && std::any_of(compile_diagnostics.begin(), compile_diagnostics.end(),
                         [](const Diagnostic& d) { return d.code == "memory-limit"; }))
    return {false, errors_of(compile_diagnostics)};
  // Hashed while the old plan's graph is still alive (the plan points into it).
  const std::vector<std::vector<uint64_t>> before = all_output_hashes_locked();
  const std::optional<double> proxy =
      proxy_plan_ ? std::optional<double>(proxy_plan_->proxy) : std::nullopt;
  edits_ = std::move(edits);
  graph_ = std::move(graph);
  load_diagnostics_ = std::move(diagnostics);
  ++version_;
  adopt_plan_locked(std::move(plan), ok, std::move(compile_diagnostics));
  if (plan_ok_) {
    // The proxy in use again, so that what the edit did not change stays cached for it.
    if (proxy) proxy_plan_locked(*proxy);
    drop_superseded_locked(before);
  }
  return {true, {}};
}

void Session::drop_superseded_locked(const std::vector<std::vector<uint64_t>>& before) {
  // The outputs of the edited node and everything below it, as they were before the edit:
  // a slider drag makes dozens, and kept they would hold planes that the new outputs then
  // take as fresh pages (faulting them in costs more than the kernels: performance.md).
  std::set<uint64_t> current;
  for (const auto& ports : all_output_hashes_locked()) current.insert(ports.begin(), ports.end());
  for (const auto& ports : before)
    for (uint64_t hash : ports)
      if (!current.count(hash)) cache_.erase(hash);
}

EditResult Session::set_position(const std::string& node, const Json& position) {
  std::lock_guard lock(mutex_);
  if (!graph_ok_ || !graph_->find(node))
    return {false, {error("view-node", "the graph has no node '" + node + "'")}};
  const bool valid =
      position.is_array() && position.size() == 2 &&
      std::all_of(position.begin(), position.end(), [](const Json& v) {
        return v.is_number() && std::isfinite(v.get<double>()) && std::fabs(v.get<double>()) < 1e6;
      });
  if (!valid)
    return {false,
            {error("view-position",
                   "a position is [x, y], two numbers within +-1e6, got " + position.dump())}};
  position_edits_[node] = position;
  ++version_;
  return {true, {}};
}

EditResult Session::set_frame(int frame) {
  std::lock_guard lock(mutex_);
  if (std::find(frames_.begin(), frames_.end(), frame) == frames_.end())
    return {false,
            {error("view-frame",
                   "frame " + std::to_string(frame) + " is not one of the viewer's frames")}};
  if (frame != frame_) {
    frame_ = frame;
    ++version_;
    compile_locked();
  }
  return {true, {}};
}

std::vector<std::string> Session::save() {
  std::lock_guard lock(mutex_);
  const std::string& path = options_.graph_path;
  auto on_disk = read_text(path);
  if (!on_disk)
    throw Failure({Severity::error, "view-save", "cannot read the graph file", {path}, {}},
                  ExitCode::frame_failed);
  if (*on_disk != text_) {
    load_locked();
    throw Failure({Severity::error,
                   "view-save-conflict",
                   "the file changed on disk since it was loaded: it is loaded again now, with "
                   "the edits that still apply; save again to write them",
                   {path},
                   {}},
                  ExitCode::frame_failed);
  }
  graph::JsonDocument document;
  std::vector<Diagnostic> diagnostics;
  if (!graph::parse_jsonc(text_, path, document, diagnostics))
    throw Failure(errors_of(diagnostics).front(), ExitCode::usage);
  std::vector<graph::GraphEdit> edits;
  std::vector<std::string> changed;
  for (const auto& e : edits_) {
    // A --set path of the command line, relative to where the viewer started, goes into the
    // file relative to the file's folder, where the file's paths resolve from.
    Json value = e.value;
    if (!e.base_dir.empty()) {
      const std::filesystem::path file_folder =
          std::filesystem::absolute(std::filesystem::path(path).parent_path()).lexically_normal();
      value = path_seen_from_locked(e, std::filesystem::path(e.base_dir));
      if (value.is_string() && value != e.value)
        value = std::filesystem::path(value.get<std::string>())
                    .lexically_relative(file_folder)
                    .string();
    }
    edits.push_back({e.node, "params", e.param, value});
    changed.push_back(e.node + "." + e.param);
  }
  for (const auto& [node, position] : position_edits_) {
    edits.push_back({node, "position", "", position});
    changed.push_back(node + ".position");
  }
  const std::string text = graph::apply_graph_edits(text_, document, edits);
  io::write_file_atomically(path, text);
  edits_.clear();
  position_edits_.clear();
  load_locked();
  return changed;
}

bool Session::reload_if_changed() {
  std::error_code ec;
  const auto mtime = std::filesystem::last_write_time(options_.graph_path, ec);
  const auto size = std::filesystem::file_size(options_.graph_path, ec);
  std::lock_guard lock(mutex_);
  if (mtime == mtime_ && size == size_) {
    // A file rewritten to the same size within the file system's timestamp tick (a few ms on
    // ext4) keeps both. Only a file changed in the last seconds can be one: compare its text
    // then, and not on every poll of a file nobody touches.
    const bool recent = std::filesystem::file_time_type::clock::now() - mtime < kTimestampTick;
    auto text = recent ? read_text(options_.graph_path) : std::nullopt;
    if (!text || *text == text_) return false;
  }
  load_locked();
  return true;
}

void Session::ensure_frame_locked(std::optional<int> frame) {
  if (!frame || *frame == frame_) return;
  if (std::find(frames_.begin(), frames_.end(), *frame) == frames_.end())
    fail_usage("view-frame",
               "frame " + std::to_string(*frame) + " is not one of the viewer's frames");
  frame_ = *frame;
  ++version_;
  compile_locked();
}

std::shared_ptr<const Image> Session::evaluate_locked(const ImageQuery& query, Region& region,
                                                      double& compute_ms, double& proxy) {
  ensure_frame_locked(query.frame);
  if (!graph_ok_ || !plan_ok_) {
    auto errors = errors_of(graph_ok_ ? compile_diagnostics_ : load_diagnostics_);
    throw Failure(
        errors.empty() ? error("view-graph-invalid", "the graph has errors") : errors.front(),
        ExitCode::usage);
  }
  int p = plan_index_locked(query.node);
  if (p < 0) fail_usage("view-node", "the graph has no node '" + query.node + "'");
  int port = 0;
  const graph::PlanNode& pn = plan_->nodes[size_t(p)];
  if (pn.source->spec->kind == graph::NodeKind::sink) {
    // A Write shows the image it writes.
    port = pn.inputs[0].port;
    p = pn.inputs[0].node;
  } else if (!query.port.empty()) {
    port = pn.source->spec->output_index(query.port);
    if (port < 0)
      fail_usage("view-port", "node '" + query.node + "' has no output '" + query.port + "'");
  }
  const Region frame = Region::of_size(plan_->width, plan_->height);
  region = region.empty() ? frame : region.intersect(frame);
  if (region.empty()) fail_usage("view-region", "the region lies outside the image");
  const graph::Plan* plan = plan_.get();
  Region computed = region;
  if (proxy > 1 && !proxy_plan_locked(proxy)) proxy = 1;  // the full size serves then
  if (proxy > 1) {
    plan = proxy_plan_.get();
    computed = graph::proxy_region(region, proxy);
  }
  graph::RunStats stats;
  const auto start = std::chrono::steady_clock::now();
  std::shared_ptr<const Image> image;
  try {
    image = graph::evaluate(*plan, cache_, stats, {p, port, computed});
  } catch (const Failure& f) {
    run_diagnostics_ = {f.diagnostic()};
    throw;
  }
  run_diagnostics_.clear();
  compute_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  runs_.clear();
  for (const auto& n : stats.nodes) {
    NodeRun run;
    run.ms = n.seconds * 1000;
    run.state = n.executions > 0 ? "computed" : n.cache_hits > 0 ? "cached" : "idle";
    runs_[n.id] = run;
  }
  return image;
}

ViewedImage Session::image(const ImageQuery& query) {
  std::lock_guard lock(mutex_);
  ViewedImage viewed;
  DisplayRequest request = query.display;
  // Zoomed out, the engine computes at the largest of kProxies the view's scale holds (a
  // proxy: graph/proxy.h), and the display filters the rest of the way down.
  double proxy = 1;
  if (request.scale <= 8)
    for (double p : kProxies)
      if (p <= request.scale + 1e-9) proxy = p;
  auto image = evaluate_locked(query, request.region, viewed.compute_ms, proxy);
  viewed.proxy = proxy;
  if (request.display.empty() && request.view.empty())
    std::tie(request.display, request.view) = display_view_locked();
  request.proxy = proxy;
  const auto start = std::chrono::steady_clock::now();
  viewed.image = to_display(*image, request);
  viewed.display_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return viewed;
}

Json Session::probe(const ImageQuery& query, int x, int y) {
  std::lock_guard lock(mutex_);
  double ms = 0;
  if (plan_ok_ && !Region::of_size(plan_->width, plan_->height).contains(x, y))
    fail_usage("view-probe",
               "pixel " + std::to_string(x) + "," + std::to_string(y) + " lies outside the image");
  Region pixel{x, y, x + 1, y + 1};
  double full_size = 1;  // the probe reads the full frame's values
  auto image = evaluate_locked(query, pixel, ms, full_size);
  Json channels = Json::object();
  const Region& window = image->data_window();
  for (const auto& c : image->channels()) {
    // JSON has no NaN or infinity: those are written as text, as the page shows them.
    const float v = c.plane.at(x - window.x0, y - window.y0);
    channels[c.name] = std::isfinite(v) ? Json(v)
                                        : Json(std::isnan(v) ? "NaN"
                                               : v > 0       ? "inf"
                                                             : "-inf");
  }
  DisplayRequest request;
  request.region = pixel;
  std::tie(request.display, request.view) = display_view_locked();
  const DisplayImage shown = to_display(*image, request);
  const std::vector<int> codes(shown.rgba.get(), shown.rgba.get() + 4);
  return {{"x", x}, {"y", y}, {"channels", channels}, {"display", codes}};
}

}  // namespace inkpass::view
