#include "graph/graph.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

#include "core/text.h"
#include "io/frames.h"

namespace inkpass::graph {

ParamOverride parse_param_override(const std::string& text) {
  size_t eq = text.find('=');
  size_t dot = text.find('.');
  if (eq == std::string::npos || dot == std::string::npos || dot > eq || dot == 0 || dot + 1 == eq)
    fail_usage("set-syntax", "--set '" + text + "' is not node.param=value",
               "for example --set ink.width_px=3");
  ParamOverride o;
  o.node = text.substr(0, dot);
  o.param = text.substr(dot + 1, eq - dot - 1);
  o.text = text;
  std::string value = text.substr(eq + 1);
  o.value = Json::parse(value, nullptr, /*allow_exceptions=*/false);
  if (o.value.is_discarded()) o.value = value;  // a bare word is a string
  return o;
}

std::string node_name(const GraphNode& node) {
  return "node '" + node.id + "' (" + node.type + ")";
}

const GraphNode* Graph::find(std::string_view id) const {
  int i = index_of(id);
  return i < 0 ? nullptr : &nodes[size_t(i)];
}

int Graph::index_of(std::string_view id) const {
  if (index_.size() == nodes.size()) {  // current unless nodes were added or renamed since
    const auto it = index_.find(std::string(id));
    if (it == index_.end()) return -1;
    if (nodes[size_t(it->second)].id == id) return it->second;
  }
  for (size_t i = 0; i < nodes.size(); ++i)
    if (nodes[i].id == id) return int(i);
  return -1;
}

void Graph::index_nodes() {
  index_.clear();
  for (size_t i = 0; i < nodes.size(); ++i) index_.emplace(nodes[i].id, int(i));
}

SourceLocation Graph::where_node(const GraphNode& node) const {
  return document.where(node.pointer, /*key=*/true);
}

SourceLocation Graph::where_param(const GraphNode& node, std::string_view param) const {
  std::string p = pointer_child(pointer_child(node.pointer, "params"), param);
  if (document.value_at.count(p)) return document.where(p);
  return where_node(node);  // a default: point at the node
}

SourceLocation Graph::where_input(const GraphNode& node, std::string_view input) const {
  std::string p = pointer_child(pointer_child(node.pointer, "inputs"), input);
  if (document.value_at.count(p)) return document.where(p);
  return where_node(node);
}

namespace {

std::string quote(std::string_view s) {
  return "'" + std::string(s) + "'";
}

std::string json_type_name(const Json& v) {
  if (v.is_boolean()) return "a boolean";
  if (v.is_number_integer()) return "an integer";
  if (v.is_number()) return "a number";
  if (v.is_string()) return "a string";
  if (v.is_array()) return "an array";
  if (v.is_object()) return "an object";
  return "null";
}

std::string format_number(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

std::optional<ParamProblem> check_range(const ParamSpec& spec, double v, const char* what) {
  if (v < spec.min || v > spec.max) {
    std::string range = std::isinf(spec.max)   ? ">= " + format_number(spec.min)
                        : std::isinf(spec.min) ? "<= " + format_number(spec.max)
                                               : "in [" + format_number(spec.min) + ", " +
                                                     format_number(spec.max) + "]";
    return ParamProblem{
        "param-range", std::string(what) + " must be " + range + ", got " + format_number(v), {}};
  }
  return std::nullopt;
}

}  // namespace

std::optional<ParamProblem> check_param_value(const ParamSpec& spec, const Json& v) {
  auto wrong_type = [&](const std::string& expected) {
    return ParamProblem{"param-type", "expected " + expected + ", got " + json_type_name(v), {}};
  };
  switch (spec.type) {
    case ParamType::boolean:
      if (!v.is_boolean()) return wrong_type("true or false");
      return std::nullopt;
    case ParamType::integer:
      if (!v.is_number_integer()) return wrong_type("an integer");
      return check_range(spec, double(v.get<int64_t>()), "the value");
    case ParamType::number:
      if (!v.is_number()) return wrong_type("a number");
      return check_range(spec, v.get<double>(), "the value");
    case ParamType::string:
      if (!v.is_string()) return wrong_type("a string");
      return std::nullopt;
    case ParamType::path:
      if (!v.is_string()) return wrong_type("a file path (string)");
      if (v.get<std::string>().empty()) return ParamProblem{"param-range", "the path is empty", {}};
      try {
        io::expand_frame_pattern(v.get<std::string>(), 1);
      } catch (const Failure& f) {
        return ParamProblem{"param-range", f.diagnostic().message, {}};
      }
      return std::nullopt;
    case ParamType::choice: {
      if (!v.is_string()) return wrong_type("one of " + join(spec.choices));
      const auto& s = v.get_ref<const std::string&>();
      for (const auto& c : spec.choices)
        if (c == s) return std::nullopt;
      ParamProblem p{
          "param-enum", "must be one of " + join(spec.choices) + "; got " + quote(s), {}};
      if (auto m = did_you_mean(s, spec.choices)) p.hint = "did you mean " + quote(*m) + "?";
      return p;
    }
    case ParamType::color: {
      if (v.is_number()) return check_range(spec, v.get<double>(), "the value");
      if (!v.is_array() || (v.size() != 3 && v.size() != 4))
        return wrong_type("a number or an array of 3 or 4 numbers");
      for (const auto& e : v) {
        if (!e.is_number()) return wrong_type("an array of 3 or 4 numbers");
        if (auto p = check_range(spec, e.get<double>(), "each component")) return p;
      }
      return std::nullopt;
    }
    case ParamType::size: {
      if (!v.is_array() || v.size() != 2 || !v[0].is_number_integer() || !v[1].is_number_integer())
        return wrong_type("[width, height] in whole pixels");
      for (const auto& e : v)
        if (auto p = check_range(spec, double(e.get<int64_t>()), "width and height")) return p;
      return std::nullopt;
    }
    case ParamType::object:
      if (!v.is_object()) return wrong_type("an object");
      return std::nullopt;
  }
  return std::nullopt;
}

namespace {

class Loader {
 public:
  Loader(const Registry& registry, Graph& graph, std::vector<Diagnostic>& diagnostics)
      : registry_(registry), graph_(graph), diagnostics_(diagnostics) {}

  bool errors() const { return errors_; }

  void error(std::string code, std::string message, SourceLocation where, std::string hint = {}) {
    diagnostics_.push_back(Diagnostic{Severity::error, std::move(code), std::move(message),
                                      std::move(where), std::move(hint)});
    errors_ = true;
  }
  void warning(std::string code, std::string message, SourceLocation where) {
    diagnostics_.push_back(
        Diagnostic{Severity::warning, std::move(code), std::move(message), std::move(where), {}});
  }

  SourceLocation at(std::string_view pointer, bool key = false) const {
    return graph_.document.where(pointer, key);
  }

  void load(const std::vector<ParamOverride>& overrides) {
    overrides_ = &overrides;
    const Json& root = graph_.document.value;
    if (!root.is_object()) {
      error("format", "a graph file must be a JSON object", at(""));
      return;
    }
    check_keys(root, "", {"format", "version", "frames", "nodes", "description"}, "the graph");
    if (!root.contains("format") || root["format"] != "inkpass-graph") {
      error("format",
            root.contains("format") ? "\"format\" must be \"inkpass-graph\""
                                    : "missing \"format\": \"inkpass-graph\"",
            at(root.contains("format") ? "/format" : ""),
            "an inkpass graph starts with { \"format\": \"inkpass-graph\", \"version\": 1, ...");
      return;
    }
    if (!root.contains("version") || !root["version"].is_number_integer()) {
      error("version", "missing or non-integer \"version\"",
            at(root.contains("version") ? "/version" : ""),
            "this inkpass writes and reads \"version\": 1");
      return;
    }
    int64_t version = root["version"].get<int64_t>();
    if (version > kGraphVersion) {
      error("version-newer",
            "graph version " + std::to_string(version) + " is newer than this inkpass reads (" +
                std::to_string(kGraphVersion) + ")",
            at("/version"), "upgrade inkpass to run this graph");
      return;
    }
    if (version < 1) {
      error("version",
            "graph version " + std::to_string(version) + " does not exist (the first is 1)",
            at("/version"));
      return;
    }
    if (root.contains("frames")) {
      if (!root["frames"].is_string()) {
        error("frames", "\"frames\" must be a frame spec string such as \"1-24\"", at("/frames"));
      } else {
        try {
          io::parse_frame_spec(root["frames"].get<std::string>());
          graph_.frames = root["frames"].get<std::string>();
        } catch (const Failure& f) {
          error("frames", f.diagnostic().message, at("/frames"));
        }
      }
    }
    if (!root.contains("nodes") || !root["nodes"].is_object()) {
      error("nodes", "missing \"nodes\": an object of nodes keyed by id",
            at(root.contains("nodes") ? "/nodes" : ""));
      return;
    }
    for (const auto& [id, body] : root["nodes"].items()) load_node(id, body);
    graph_.index_nodes();
    apply_overrides(overrides);
    resolve_links();
    if (!errors_) check_cycles();
    check_outputs();
  }

 private:
  const Registry& registry_;
  Graph& graph_;
  std::vector<Diagnostic>& diagnostics_;
  bool errors_ = false;
  const std::vector<ParamOverride>* overrides_ = nullptr;

  void check_keys(const Json& object, const std::string& pointer,
                  const std::vector<std::string>& allowed, const std::string& what) {
    for (const auto& [key, value] : object.items()) {
      (void)value;
      bool known = false;
      for (const auto& a : allowed) known = known || a == key;
      if (known) continue;
      std::string hint;
      if (auto m = did_you_mean(key, allowed)) hint = "did you mean " + quote(*m) + "?";
      error("key-unknown", what + " has no key " + quote(key) + " (allowed: " + join(allowed) + ")",
            at(pointer_child(pointer, key), true), hint);
    }
  }

  static bool valid_id(const std::string& id) {
    if (id.empty() || !(std::isalpha(static_cast<unsigned char>(id[0])) || id[0] == '_'))
      return false;
    for (char c : id)
      if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-')) return false;
    return true;
  }

  void load_node(const std::string& id, const Json& body) {
    std::string pointer = pointer_child("/nodes", id);
    if (!valid_id(id)) {
      error("node-id",
            "node id " + quote(id) +
                " must start with a letter or '_' and hold only letters, digits, '_' and '-'",
            at(pointer, true), "'.' separates a node from its port in links");
      return;
    }
    if (!body.is_object()) {
      error("node-syntax", "node " + quote(id) + " must be an object with a \"type\"", at(pointer));
      return;
    }
    check_keys(body, pointer, {"type", "inputs", "params", "position", "label"},
               "node " + quote(id));
    if (!body.contains("type") || !body["type"].is_string()) {
      error("node-syntax", "node " + quote(id) + " has no \"type\" string", at(pointer, true));
      return;
    }
    GraphNode node;
    node.id = id;
    node.type = body["type"].get<std::string>();
    node.pointer = pointer;
    node.spec = registry_.find(node.type);
    if (node.spec == nullptr) {
      std::vector<std::string> types;
      for (const NodeSpec* s : registry_.specs()) types.push_back(s->type);
      std::string hint = "run 'inkpass nodes' for the list";
      if (auto m = did_you_mean(node.type, types)) hint = "did you mean " + quote(*m) + "?";
      error("node-type-unknown", "node " + quote(id) + " has unknown type " + quote(node.type),
            at(pointer_child(pointer, "type")), hint);
      return;
    }
    if (body.contains("position")) {
      const Json& p = body["position"];
      if (!p.is_array() || p.size() != 2 || !p[0].is_number() || !p[1].is_number())
        error("node-syntax", node_name(node) + ": \"position\" must be [x, y]",
              at(pointer_child(pointer, "position")));
    }
    for (const auto& p : node.spec->params) node.params[p.name] = p.default_value;
    if (body.contains("params")) {
      const Json& params = body["params"];
      std::string params_pointer = pointer_child(pointer, "params");
      if (!params.is_object()) {
        error("node-syntax", node_name(node) + ": \"params\" must be an object",
              at(params_pointer));
      } else {
        for (const auto& [name, value] : params.items())
          set_param(node, name, value, at(pointer_child(params_pointer, name), true),
                    at(pointer_child(params_pointer, name)));
      }
    }
    for (const auto& p : node.spec->params)
      if (p.default_value.is_null() && node.params[p.name].is_null() &&
          !overridden(node.id, p.name))
        error("param-missing",
              node_name(node) + ": required parameter " + quote(p.name) + " is not set",
              at(pointer, true), p.doc);
    node.inputs.resize(node.spec->inputs.size());
    if (body.contains("inputs")) {
      const Json& inputs = body["inputs"];
      std::string inputs_pointer = pointer_child(pointer, "inputs");
      if (!inputs.is_object()) {
        error("node-syntax", node_name(node) + ": \"inputs\" must be an object",
              at(inputs_pointer));
      } else {
        for (const auto& [port, value] : inputs.items()) {
          std::string port_pointer = pointer_child(inputs_pointer, port);
          int index = node.spec->input_index(port);
          if (index < 0) {
            std::vector<std::string> names;
            for (const auto& i : node.spec->inputs) names.push_back(i.name);
            std::string hint = names.empty() ? "it has no inputs" : "its inputs: " + join(names);
            if (auto m = did_you_mean(port, names)) hint = "did you mean " + quote(*m) + "?";
            error("input-unknown", node_name(node) + " has no input " + quote(port),
                  at(port_pointer, true), hint);
            continue;
          }
          if (!value.is_string()) {
            error("link-bad",
                  node_name(node) + ": input " + quote(port) +
                      " must be a link string \"node\" or \"node.port\"",
                  at(port_pointer));
            continue;
          }
          std::string text = value.get<std::string>();
          size_t dot = text.find('.');
          Link link;
          link.text = text;
          link.node = text.substr(0, dot);
          link.port = dot == std::string::npos ? "" : text.substr(dot + 1);
          node.inputs[size_t(index)] = link;
        }
      }
    }
    graph_.nodes.push_back(std::move(node));
  }

  bool overridden(const std::string& node, const std::string& param) const {
    for (const auto& o : *overrides_)
      if (o.node == node && o.param == param) return true;
    return false;
  }

  void set_param(GraphNode& node, const std::string& name, const Json& value, SourceLocation key_at,
                 SourceLocation value_at) {
    const ParamSpec* spec = node.spec->find_param(name);
    if (spec == nullptr) {
      std::vector<std::string> names;
      for (const auto& p : node.spec->params) names.push_back(p.name);
      std::string hint = names.empty() ? "it has no parameters" : "its parameters: " + join(names);
      if (auto m = did_you_mean(name, names)) hint = "did you mean " + quote(*m) + "?";
      error("param-unknown", node_name(node) + " has no parameter " + quote(name), key_at, hint);
      return;
    }
    if (auto problem = check_param_value(*spec, value)) {
      error(problem->code, node_name(node) + ": parameter " + quote(name) + ": " + problem->message,
            value_at, problem->hint);
      return;
    }
    node.params[name] = value;
  }

  void apply_overrides(const std::vector<ParamOverride>& overrides) {
    for (const auto& o : overrides) {
      SourceLocation where{"--set " + o.text, 0, 0};
      int index = graph_.index_of(o.node);
      if (index < 0) {
        std::vector<std::string> ids;
        for (const auto& n : graph_.nodes) ids.push_back(n.id);
        std::string hint;
        if (auto m = did_you_mean(o.node, ids)) hint = "did you mean " + quote(*m) + "?";
        error("set-node-unknown", "the graph has no node " + quote(o.node), where, hint);
        continue;
      }
      GraphNode& node = graph_.nodes[size_t(index)];
      Json value = o.value;
      const ParamSpec* spec = node.spec->find_param(o.param);
      if (!o.base_dir.empty() && spec && spec->type == ParamType::path && value.is_string()) {
        const std::filesystem::path path(value.get<std::string>());
        if (!path.empty() && path.is_relative())
          value = (std::filesystem::path(o.base_dir) / path).lexically_normal().string();
      }
      set_param(node, o.param, value, where, where);
    }
  }

  void resolve_links() {
    for (auto& node : graph_.nodes) {
      for (size_t i = 0; i < node.inputs.size(); ++i) {
        const InputSpec& input = node.spec->inputs[i];
        SourceLocation where = graph_.where_input(node, input.name);
        auto& link = node.inputs[i];
        if (!link) {
          if (!input.optional)
            error("input-missing",
                  node_name(node) + ": required input " + quote(input.name) + " is not linked",
                  graph_.where_node(node),
                  "add \"inputs\": { \"" + input.name + "\": \"<node>.<port>\" }");
          continue;
        }
        const GraphNode* producer = graph_.find(link->node);
        if (producer == nullptr) {
          std::vector<std::string> ids;
          for (const auto& n : graph_.nodes) ids.push_back(n.id);
          std::string hint;
          if (auto m = did_you_mean(link->node, ids)) hint = "did you mean " + quote(*m) + "?";
          error("link-bad",
                node_name(node) + ": input " + quote(input.name) + " links to " +
                    quote(link->text) + ", but there is no node " + quote(link->node),
                where, hint);
          link.reset();
          continue;
        }
        if (producer->spec->outputs.empty()) {
          error("link-bad",
                node_name(node) + ": input " + quote(input.name) + " links to " +
                    quote(producer->id) + " (" + producer->type + "), which has no outputs",
                where);
          link.reset();
          continue;
        }
        if (link->port.empty()) link->port = producer->spec->outputs.front().name;
        if (producer->spec->output_index(link->port) < 0) {
          std::vector<std::string> names;
          for (const auto& o : producer->spec->outputs) names.push_back(o.name);
          std::string hint = "its outputs: " + join(names);
          if (auto m = did_you_mean(link->port, names)) hint = "did you mean " + quote(*m) + "?";
          error("link-bad",
                node_name(node) + ": input " + quote(input.name) + " links to " +
                    quote(link->text) + ", but " + producer->type + " has no output " +
                    quote(link->port),
                where, hint);
          link.reset();
        }
      }
    }
  }

  // Depth-first with an explicit stack: a chain of 100,000 nodes must not overflow the
  // call stack (issue 18).
  void check_cycles() {
    enum class Mark { none, active, done };
    std::vector<Mark> marks(graph_.nodes.size(), Mark::none);
    struct Frame {
      int node;
      size_t next_input;
    };
    std::vector<Frame> path;  // the active nodes, reader before producer
    for (size_t root = 0; root < graph_.nodes.size(); ++root) {
      if (marks[root] != Mark::none) continue;
      marks[root] = Mark::active;
      path.push_back({int(root), 0});
      while (!path.empty()) {
        Frame& top = path.back();
        const auto& inputs = graph_.nodes[size_t(top.node)].inputs;
        if (top.next_input == inputs.size()) {
          marks[size_t(top.node)] = Mark::done;
          path.pop_back();
          continue;
        }
        const auto& link = inputs[top.next_input++];
        if (!link) continue;
        const int j = graph_.index_of(link->node);
        if (marks[size_t(j)] == Mark::active) {
          // The path runs reader -> producer; print it in data-flow order, from j.
          auto start =
              std::find_if(path.begin(), path.end(), [j](const Frame& f) { return f.node == j; });
          std::string text = graph_.nodes[size_t(j)].id;
          for (auto k = path.end(); k != start + 1;)
            text += " -> " + graph_.nodes[size_t((--k)->node)].id;
          text += " -> " + graph_.nodes[size_t(j)].id;
          error("cycle", "the graph has a cycle: " + text,
                graph_.where_node(graph_.nodes[size_t(j)]),
                "a node cannot depend on its own output");
          return;
        }
        if (marks[size_t(j)] == Mark::none) {
          marks[size_t(j)] = Mark::active;
          path.push_back({j, 0});
        }
      }
    }
  }

  void check_outputs() {
    for (const auto& n : graph_.nodes)
      if (n.spec->kind == NodeKind::sink) return;
    error("no-output", "the graph has no output node, so it would compute nothing", at("/nodes"),
          "add a Write node");
  }
};

}  // namespace

bool load_graph_text(std::string_view text, const std::string& path, const Registry& registry,
                     const std::vector<ParamOverride>& overrides, Graph& graph,
                     std::vector<Diagnostic>& diagnostics) {
  graph = Graph{};
  graph.file = path;
  graph.dir = std::filesystem::absolute(std::filesystem::path(path)).parent_path().string();
  if (!parse_jsonc(text, path, graph.document, diagnostics)) return false;
  Loader loader(registry, graph, diagnostics);
  loader.load(overrides);
  return !loader.errors();
}

bool load_graph(const std::string& path, const Registry& registry,
                const std::vector<ParamOverride>& overrides, Graph& graph,
                std::vector<Diagnostic>& diagnostics) {
  auto unreadable = [&](const char* message) {
    diagnostics.push_back(
        Diagnostic{Severity::error, "graph-unreadable", message, SourceLocation{path, 0, 0}, {}});
    return false;
  };
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    return unreadable("is a directory, not a graph file");
  constexpr uintmax_t kMaxGraphBytes = 16 << 20;  // a graph is text; 16 MiB is absurd already
  const uintmax_t size = std::filesystem::file_size(path, ec);
  std::ifstream in(path, std::ios::binary);
  if (ec || !in) return unreadable("cannot open the graph file");
  if (size > kMaxGraphBytes) return unreadable("the graph file is larger than 16 MiB");
  std::string text(size_t(size), '\0');
  in.read(text.data(), std::streamsize(size));
  text.resize(size_t(in.gcount()));
  return load_graph_text(text, path, registry, overrides, graph, diagnostics);
}

}  // namespace inkpass::graph
