#pragma once
// Writing edited values back into a graph file (the viewer's "Save"), changing only their
// text: comments, key order, whitespace and formatting elsewhere stay byte-identical. The
// parse (jsonc.h) records every value's byte span; an edit replaces that span, or inserts
// a new member after the last member of its object.

#include <string>
#include <string_view>
#include <vector>

#include "graph/jsonc.h"

namespace inkpass::graph {

// One value to write: a node's parameter ("params", name) or its position ("position", "").
struct GraphEdit {
  std::string node;    // node id
  std::string member;  // "params" or "position"
  std::string param;   // the parameter name for "params"; empty for "position"
  Json value;          // the new value
};

// Returns `text` with each edit applied: an existing value's span replaced by the new
// value's compact JSON text (json_value_text); a parameter absent from the file inserted
// into the node's "params" object after its last member, as `, "name": value` (an empty
// object `{}` or `{ }` becomes `{ "name": value }`; one holding a comment or a line break
// gets ` "name": value` right after its '{'); a node without "params" (or without "position")
// given the member after its last member (`, "position": [120, 40]`). Edits apply in order
// (a later edit of the same value wins; new members are written in the order first edited),
// all computed on the original offsets. Throws Failure (ExitCode::usage, code "graph-edit")
// naming the file and node when the node does not exist in the document, when it or its
// "params" is not an object, when `member` is neither "params" nor "position", or when a
// value cannot be written as JSON (NaN, infinity). `doc` must be the parse of `text`.
std::string apply_graph_edits(std::string_view text, const JsonDocument& doc,
                              const std::vector<GraphEdit>& edits);

// A value as compact JSON text in the sample files' style: numbers in the shortest form
// that reads back to the same double ("0.1"), integral doubles without ".0" ("3"); arrays
// "[1, 0.5, 0]", objects "{ "a": 1, "b": 2 }", empty ones "[]" and "{}"; strings with '"',
// '\' and control characters escaped, other bytes as they are. Throws Failure (usage,
// "graph-edit") for NaN and infinity, which JSON cannot hold, and for values nested deeper
// than 100 levels (the parser would refuse the file).
std::string json_value_text(const Json& value);

}  // namespace inkpass::graph
