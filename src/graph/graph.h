#pragma once
// A graph file, loaded and checked (design.md, graph files):
//
//   { "format": "inkpass-graph", "version": 1,
//     "frames": "1-24",                       // optional: the frames a plain `comp` runs
//     "nodes": { "id": { "type": "Blur", "inputs": { "image": "read.beauty" },
//                        "params": { "sigma_px": 2 }, "position": [120, 40] } } }
//
// Loading checks everything that needs no image file: syntax, duplicate keys, format and
// version, node types, parameters (type, range, choice), ports, links, cycles and the
// presence of an output. Channels and sizes need the files' headers: compile (engine.h).

#include <map>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "graph/jsonc.h"
#include "graph/node.h"

namespace inkpass::graph {

inline constexpr int kGraphVersion = 1;  // the newest graph version this build reads

struct Link {
  std::string node;  // the producing node's id
  std::string port;  // its output port ("" in the file: the main output, resolved here)
  std::string text;  // as written: "aovs.depth"
};

struct GraphNode {
  std::string id;
  std::string type;
  const NodeSpec* spec = nullptr;
  Json params = Json::object();             // every parameter, resolved: defaults, file, --set
  std::vector<std::optional<Link>> inputs;  // per input port of the spec
  std::string pointer;                      // JSON pointer of the node: "/nodes/<id>"
};

// "node 'ink' (Outline)": how messages name a node.
std::string node_name(const GraphNode& node);

// `--set node.param=value`; the value is JSON when it parses as JSON, else a string.
struct ParamOverride {
  std::string node;
  std::string param;
  Json value;
  std::string text;  // as given
  // Where a relative path value resolves from. Empty: the graph file's folder, as a path in
  // the file does (the viewer's panel). A path typed on a command line is relative to the
  // current folder, as oiiotool and Nuke's -F read one: comp and validate set it to that.
  std::string base_dir;
};
// Throws Failure (usage, "set-syntax") when `text` is not node.param=value.
ParamOverride parse_param_override(const std::string& text);

struct Graph {
  std::string file;  // as given, for messages
  std::string dir;   // relative paths resolve from here
  std::optional<std::string> frames;
  std::vector<GraphNode> nodes;  // in file order
  JsonDocument document;

  const GraphNode* find(std::string_view id) const;
  int index_of(std::string_view id) const;  // -1 when absent; O(1) after index_nodes()
  // Builds the id -> index map that index_of uses (load_graph calls it once the nodes are
  // read). Without a current map, index_of scans: a graph of 100,000 nodes must not.
  void index_nodes();
  SourceLocation where_node(const GraphNode& node) const;
  SourceLocation where_param(const GraphNode& node, std::string_view param) const;
  SourceLocation where_input(const GraphNode& node, std::string_view input) const;

 private:
  std::unordered_map<std::string, int> index_;
};

// Reads and checks a graph file. Appends every problem found to `diagnostics` (errors and
// warnings) and returns false when any is an error. A file that cannot be read is an
// error with code "graph-unreadable".
bool load_graph(const std::string& path, const Registry& registry,
                const std::vector<ParamOverride>& overrides, Graph& graph,
                std::vector<Diagnostic>& diagnostics);
// The same from text in memory; `path` names it in messages and sets the folder.
bool load_graph_text(std::string_view text, const std::string& path, const Registry& registry,
                     const std::vector<ParamOverride>& overrides, Graph& graph,
                     std::vector<Diagnostic>& diagnostics);

// Checks one value against a parameter's spec: the code ("param-type", "param-range",
// "param-enum") and message, or nothing when the value is valid.
struct ParamProblem {
  std::string code;
  std::string message;
  std::string hint;
};
std::optional<ParamProblem> check_param_value(const ParamSpec& spec, const Json& value);

}  // namespace inkpass::graph
