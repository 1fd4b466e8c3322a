#pragma once
// JSON with comments, parsed with a position for every key and value.
//
// nlohmann-json accepts comments but gives no positions and keeps the last of duplicate
// keys without a word (style.md), so graph files are parsed here: the result is an
// nlohmann::ordered_json (members in file order) plus a line:column for every value and
// every object key, addressed by JSON pointer ("/nodes/ink/params/width"), and the byte span
// of every value in the text, so an edit can replace one value's text and nothing else
// (graph_edit.h). Syntax errors stop the parse; duplicate keys are reported (all of them) and
// the first value is kept (its positions and span too).

#include <cstddef>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "core/diagnostics.h"

namespace inkpass::graph {

using Json = nlohmann::ordered_json;

struct JsonDocument {
  std::string file;  // for messages
  Json value;
  std::map<std::string, SourceLocation, std::less<>> value_at;  // pointer -> value's first char
  std::map<std::string, SourceLocation, std::less<>> key_at;    // pointer -> its key's quote
  // pointer -> the value's bytes in the text: [first, second), second one past its last
  // character (an object's or array's closing bracket, a string's closing quote).
  std::map<std::string, std::pair<size_t, size_t>, std::less<>> value_span;

  // Where a value (or, with key = true, its key) starts; falls back to the nearest
  // enclosing value that has a position, then to the file alone.
  SourceLocation where(std::string_view pointer, bool key = false) const;
};

// "/" joined with the key escaped as RFC 6901 says (~ -> ~0, / -> ~1).
std::string pointer_child(std::string_view parent, std::string_view key);

// Parses `text`; appends diagnostics (code "syntax" or "duplicate-key") and returns false
// when the document is unusable. Nesting deeper than 200 levels is a syntax error, so
// hostile input cannot exhaust the stack.
bool parse_jsonc(std::string_view text, const std::string& file, JsonDocument& out,
                 std::vector<Diagnostic>& diagnostics);

}  // namespace inkpass::graph
