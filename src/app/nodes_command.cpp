// inkpass nodes: the reference of every node type, generated from the specs (Gaffer and
// Blender keep docs beside the declaration): plain text, Markdown, or a JSON Schema of the
// graph format for editor completion.

#include <iostream>
#include <sstream>

#include "app/commands.h"
#include "core/text.h"
#include "graph/graph.h"
#include "nodes/all_nodes.h"

namespace inkpass::app {

namespace {

using graph::Json;
using graph::NodeSpec;
using graph::ParamSpec;
using graph::ParamType;

std::string range_text(const ParamSpec& p) {
  if (p.type != ParamType::number && p.type != ParamType::integer && p.type != ParamType::color &&
      p.type != ParamType::size)
    return "";
  bool low = std::isfinite(p.min), high = std::isfinite(p.max);
  std::ostringstream s;
  if (low && high)
    s << "[" << p.min << ", " << p.max << "]";
  else if (low)
    s << ">= " << p.min;
  else if (high)
    s << "<= " << p.max;
  return s.str();
}

std::string type_text(const ParamSpec& p) {
  if (p.type == ParamType::choice) {
    return join(p.choices, " | ");
  }
  return graph::to_string(p.type);
}

std::string default_text(const ParamSpec& p) {
  return p.default_value.is_null() ? "required" : p.default_value.dump();
}

void print_text(const NodeSpec& s) {
  std::cout << s.type << "  (" << s.category << ", " << graph::to_string(s.kind) << ")\n  " << s.doc
            << "\n";
  for (const auto& i : s.inputs)
    std::cout << "  input  " << i.name << (i.optional ? " (optional)" : "") << ": " << i.doc
              << "\n";
  for (const auto& o : s.outputs) std::cout << "  output " << o.name << ": " << o.doc << "\n";
  for (const auto& p : s.params) {
    std::cout << "  param  " << p.name << " (" << type_text(p) << ", default " << default_text(p);
    if (auto r = range_text(p); !r.empty()) std::cout << ", " << r;
    std::cout << "): " << p.doc << "\n";
  }
  std::cout << "\n";
}

// A Markdown table cell: GitHub's tables split at every unescaped '|', in code spans too.
std::string cell(const std::string& text) {
  std::string out;
  for (char c : text) {
    if (c == '|') out += '\\';
    out += c == '\n' ? ' ' : c;
  }
  return out;
}

void print_markdown(const NodeSpec& s) {
  std::cout << "## " << s.type << "\n\n*" << s.category << ", " << graph::to_string(s.kind)
            << " node.* " << s.doc << "\n\n";
  if (!s.inputs.empty()) {
    std::cout << "| input | | |\n|---|---|---|\n";
    for (const auto& i : s.inputs)
      std::cout << "| `" << i.name << "` | " << (i.optional ? "optional" : "required") << " | "
                << cell(i.doc) << " |\n";
    std::cout << "\n";
  }
  if (!s.outputs.empty()) {
    std::cout << "| output | |\n|---|---|\n";
    for (const auto& o : s.outputs) std::cout << "| `" << o.name << "` | " << cell(o.doc) << " |\n";
    std::cout << "\n";
  }
  if (!s.params.empty()) {
    std::cout << "| param | type | default | range | |\n|---|---|---|---|---|\n";
    for (const auto& p : s.params)
      std::cout << "| `" << p.name << "` | " << cell(type_text(p)) << " | `"
                << cell(default_text(p)) << "` | " << range_text(p) << " | " << cell(p.doc)
                << " |\n";
    std::cout << "\n";
  }
}

Json param_schema(const ParamSpec& p) {
  Json s = {{"description", p.doc}};
  if (!p.default_value.is_null()) s["default"] = p.default_value;
  auto bounded = [&](Json number) {
    if (std::isfinite(p.min)) number["minimum"] = p.min;
    if (std::isfinite(p.max)) number["maximum"] = p.max;
    return number;
  };
  switch (p.type) {
    case ParamType::boolean:
      s["type"] = "boolean";
      break;
    case ParamType::integer:
      s.update(bounded({{"type", "integer"}}));
      break;
    case ParamType::number:
      s.update(bounded({{"type", "number"}}));
      break;
    case ParamType::string:
    case ParamType::path:
      s["type"] = "string";
      break;
    case ParamType::choice:
      s["enum"] = p.choices;
      break;
    case ParamType::color:
      s["oneOf"] = Json::array({bounded({{"type", "number"}}),
                                {{"type", "array"},
                                 {"items", bounded({{"type", "number"}})},
                                 {"minItems", 3},
                                 {"maxItems", 4}}});
      break;
    case ParamType::size:
      s.update({{"type", "array"},
                {"items", bounded({{"type", "integer"}})},
                {"minItems", 2},
                {"maxItems", 2}});
      break;
    case ParamType::object:
      s["type"] = "object";
      break;
  }
  return s;
}

Json graph_schema(const graph::Registry& registry) {
  Json node_kinds = Json::array();
  for (const NodeSpec* s : registry.specs()) {
    Json params = Json::object(), inputs = Json::object();
    Json required = Json::array();
    for (const auto& p : s->params) {
      params[p.name] = param_schema(p);
      if (p.default_value.is_null()) required.push_back(p.name);
    }
    for (const auto& i : s->inputs)
      inputs[i.name] = {{"type", "string"},
                        {"description", i.doc},
                        {"pattern", "^[A-Za-z_][A-Za-z0-9_-]*(\\.[A-Za-z_]+)?$"}};
    Json node = {
        {"description", s->doc},
        {"type", "object"},
        {"properties",
         {{"type", {{"const", s->type}}},
          {"params", {{"type", "object"}, {"properties", params}, {"additionalProperties", false}}},
          {"inputs", {{"type", "object"}, {"properties", inputs}, {"additionalProperties", false}}},
          {"position",
           {{"type", "array"}, {"items", {{"type", "number"}}}, {"minItems", 2}, {"maxItems", 2}}},
          {"label", {{"type", "string"}}}}},
        {"required", {"type"}},
        {"additionalProperties", false}};
    if (!required.empty()) {
      node["required"].push_back("params");
      node["properties"]["params"]["required"] = required;
    }
    node_kinds.push_back(
        {{"if", {{"properties", {{"type", {{"const", s->type}}}}}}}, {"then", node}});
  }
  std::vector<std::string> types;
  for (const NodeSpec* s : registry.specs()) types.push_back(s->type);
  return {
      {"$schema", "http://json-schema.org/draft-07/schema#"},
      {"title", "inkpass graph"},
      {"type", "object"},
      {"required", {"format", "version", "nodes"}},
      {"additionalProperties", false},
      {"properties",
       {{"format", {{"const", "inkpass-graph"}}},
        {"version", {{"const", graph::kGraphVersion}}},
        {"frames",
         {{"type", "string"}, {"description", "Frames a plain 'inkpass comp' runs: 1-24, 1-10x2"}}},
        {"description", {{"type", "string"}}},
        {"nodes",
         {{"type", "object"},
          {"propertyNames", {{"pattern", "^[A-Za-z_][A-Za-z0-9_-]*$"}}},
          {"additionalProperties",
           {{"type", "object"},
            {"required", {"type"}},
            {"properties", {{"type", {{"enum", types}}}}},
            {"allOf", node_kinds}}}}}}}};
}

}  // namespace

Subcommand add_nodes_command(CLI::App& root) {
  struct Options {
    std::vector<std::string> types;
    bool markdown = false;
    bool json_schema = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cli =
      root.add_subcommand("nodes", "Print the reference of every node type (or of those named)");
  cli->add_option("types", o->types, "Node types to show (default: all)");
  auto* markdown = cli->add_flag("--markdown", o->markdown, "Markdown, as in docs/nodes.md");
  cli->add_flag("--json-schema", o->json_schema,
                "A JSON Schema of graph files, for editor completion")
      ->excludes(markdown);
  return {cli, [o]() {
            const graph::Registry& registry = nodes::registry();
            if (o->json_schema) {
              std::cout << graph_schema(registry).dump(2) << "\n";
              return int(ExitCode::ok);
            }
            std::vector<const NodeSpec*> chosen;
            for (const auto& t : o->types) {
              const NodeSpec* s = registry.find(t);
              if (s == nullptr) {
                std::vector<std::string> names;
                for (const NodeSpec* n : registry.specs()) names.push_back(n->type);
                auto m = graph::did_you_mean(t, names);
                fail_usage("node-type-unknown", "no node type '" + t + "'",
                           m ? "did you mean '" + *m + "'?" : "run 'inkpass nodes' for the list");
              }
              chosen.push_back(s);
            }
            if (chosen.empty()) chosen = registry.specs();
            if (o->markdown)
              std::cout << "# inkpass nodes\n\nGenerated by `inkpass nodes --markdown`.\n\n";
            for (const NodeSpec* s : chosen) (o->markdown ? print_markdown : print_text)(*s);
            return int(ExitCode::ok);
          }};
}

}  // namespace inkpass::app
