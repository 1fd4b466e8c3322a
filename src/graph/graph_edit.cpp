#include "graph/graph_edit.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <unordered_map>

#include "graph/node.h"

namespace inkpass::graph {

namespace {

// The value itself sits 4 levels down (root, nodes, node, params); the parser refuses more
// than 200 in all, so a value nested deeper than this could not be read back.
constexpr int kMaxValueDepth = 100;

struct ValueError {
  std::string message;
};

[[noreturn]] void fail_edit(SourceLocation where, std::string message, std::string hint = {}) {
  throw Failure(Diagnostic{Severity::error, "graph-edit", std::move(message), std::move(where),
                           std::move(hint)},
                ExitCode::usage);
}

void append_string(std::string& out, std::string_view s) {
  out += '"';
  for (char c : s) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\r':
        out += "\\r";
        break;
      case '\t':
        out += "\\t";
        break;
      case '\b':
        out += "\\b";
        break;
      case '\f':
        out += "\\f";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", unsigned(static_cast<unsigned char>(c)));
          out += buf;
        } else {
          out += c;
        }
    }
  }
  out += '"';
}

template <typename T>
void append_number(std::string& out, T v) {
  char buf[64];
  // For double: the shortest text that reads back to the same value, fixed or scientific,
  // whichever is shorter ("0.1", "3", "1e+300").
  auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, ec == std::errc() ? end : buf);
}

void append_value(std::string& out, const Json& v, int depth) {
  if (depth > kMaxValueDepth)
    throw ValueError{"it is nested deeper than " + std::to_string(kMaxValueDepth) + " levels"};
  switch (v.type()) {
    case Json::value_t::null:
      out += "null";
      return;
    case Json::value_t::boolean:
      out += v.get<bool>() ? "true" : "false";
      return;
    case Json::value_t::number_integer:
      append_number(out, v.get<int64_t>());
      return;
    case Json::value_t::number_unsigned:
      append_number(out, v.get<uint64_t>());
      return;
    case Json::value_t::number_float: {
      double d = v.get<double>();
      if (!std::isfinite(d)) throw ValueError{"JSON has no NaN or infinity"};
      append_number(out, d);
      return;
    }
    case Json::value_t::string:
      append_string(out, v.get_ref<const std::string&>());
      return;
    case Json::value_t::array: {
      out += '[';
      bool first = true;
      for (const auto& e : v) {
        if (!first) out += ", ";
        first = false;
        append_value(out, e, depth + 1);
      }
      out += ']';
      return;
    }
    case Json::value_t::object: {
      if (v.empty()) {
        out += "{}";
        return;
      }
      out += "{ ";
      bool first = true;
      for (const auto& [key, e] : v.items()) {
        if (!first) out += ", ";
        first = false;
        append_string(out, key);
        out += ": ";
        append_value(out, e, depth + 1);
      }
      out += " }";
      return;
    }
    case Json::value_t::binary:
    case Json::value_t::discarded:
      break;
  }
  throw ValueError{"it is not a JSON value"};
}

// Members to add to one object, in the order first edited; a later edit of a key wins.
struct NewMembers {
  std::vector<std::string> keys;
  std::unordered_map<std::string, std::string> text;  // key -> the value's text

  void set(const std::string& key, std::string value_text) {
    auto [it, inserted] = text.try_emplace(key);
    if (inserted) keys.push_back(key);
    it->second = std::move(value_text);
  }
  bool empty() const { return keys.empty(); }
};

struct NodePlan {
  const Json* body = nullptr;
  std::string pointer;  // "/nodes/<id>"
  bool has_params = false;
  NewMembers node_members;  // "params" and "position" when the node has none
  NewMembers new_params;    // parameters the file does not set
};

struct Op {
  size_t start, end;  // the bytes replaced; start == end inserts
  std::string text;
  size_t order;  // insertions at one offset keep the order they were made in
};

std::string describe(const GraphEdit& e) {
  if (e.member == "position") return "the position of node '" + e.node + "'";
  return "parameter '" + e.node + "." + e.param + "'";
}

class Editor {
 public:
  Editor(std::string_view text, const JsonDocument& doc) : text_(text), doc_(doc) {}

  std::string apply(const std::vector<GraphEdit>& edits) {
    for (const auto& e : edits) plan(e);
    for (auto& [pointer, value_text] : replacements_) {
      auto [start, end] = span(pointer);
      add_op(start, end, std::move(value_text));
    }
    for (const std::string& id : node_order_) {
      NodePlan& node = nodes_.at(id);
      if (node.has_params && !node.new_params.empty()) {
        const Json& params = node.body->at("params");
        insert_members(pointer_child(node.pointer, "params"), params, node.new_params);
      }
      if (!node.node_members.empty()) {
        if (!node.has_params && node.node_members.text.count("params"))
          node.node_members.text["params"] = object_text(node.new_params);
        insert_members(node.pointer, *node.body, node.node_members);
      }
    }
    std::stable_sort(ops_.begin(), ops_.end(),
                     [](const Op& a, const Op& b) { return a.start < b.start; });
    size_t size = text_.size();
    for (const Op& op : ops_) size += op.text.size();
    std::string out;
    out.reserve(size);
    size_t cursor = 0;
    for (const Op& op : ops_) {
      if (op.start < cursor || op.end > text_.size())
        fail_edit({doc_.file, 0, 0}, "the parsed document does not match the graph file's text");
      out.append(text_.substr(cursor, op.start - cursor));
      out += op.text;
      cursor = op.end;
    }
    out.append(text_.substr(cursor));
    return out;
  }

 private:
  std::string_view text_;
  const JsonDocument& doc_;
  std::unordered_map<std::string_view, const Json*> node_index_;
  bool indexed_ = false;
  std::unordered_map<std::string, NodePlan> nodes_;
  std::vector<std::string> node_order_;
  std::map<std::string, std::string> replacements_;  // pointer -> the new value's text
  std::vector<Op> ops_;

  void add_op(size_t start, size_t end, std::string text) {
    ops_.push_back(Op{start, end, std::move(text), ops_.size()});
  }

  std::pair<size_t, size_t> span(const std::string& pointer) const {
    auto it = doc_.value_span.find(pointer);
    if (it == doc_.value_span.end() || it->second.first > it->second.second ||
        it->second.second > text_.size())
      fail_edit(
          doc_.where(pointer),
          "the parsed document does not match the graph file's text (no span for " + pointer + ")");
    return it->second;
  }

  // `"a": 1, "b": 2`
  static std::string member_list(const NewMembers& members) {
    std::string out;
    for (size_t i = 0; i < members.keys.size(); ++i) {
      if (i > 0) out += ", ";
      append_string(out, members.keys[i]);
      out += ": " + members.text.at(members.keys[i]);
    }
    return out;
  }

  static std::string object_text(const NewMembers& members) {
    return "{ " + member_list(members) + " }";
  }

  // `, "a": 1, "b": 2` after the object's last member, or `"a": 1, "b": 2` in an empty one.
  void insert_members(const std::string& pointer, const Json& object, const NewMembers& members) {
    std::string list = member_list(members);
    if (!object.empty()) {
      auto [start, end] = span(pointer_child(pointer, (--object.end()).key()));
      (void)start;
      add_op(end, end, ", " + list);
      return;
    }
    // The object's span runs from its '{' to one past its '}'.
    auto [open, end] = span(pointer);
    if (end < open + 2 || text_[open] != '{' || text_[end - 1] != '}')
      fail_edit(doc_.where(pointer), "the parsed document does not match the graph file's text");
    const size_t close = end - 1;
    std::string_view inside = text_.substr(open + 1, close - open - 1);
    if (inside.find_first_not_of(" \t") == std::string_view::npos) {
      // "{}" or "{ }": written as the sample files write a short object.
      add_op(open + 1, close, " " + list + " ");
    } else {
      // A line break or a comment inside: keep them, the member goes first.
      add_op(open + 1, open + 1, " " + list);
    }
  }

  const Json* find_node(const std::string& id) {
    if (!indexed_) {
      indexed_ = true;
      const Json& root = doc_.value;
      if (root.is_object()) {
        auto nodes = root.find("nodes");
        if (nodes != root.end() && nodes->is_object())
          for (const auto& [key, body] : nodes->items()) node_index_.emplace(key, &body);
      }
    }
    auto it = node_index_.find(id);
    return it == node_index_.end() ? nullptr : it->second;
  }

  [[noreturn]] void fail_no_node(const GraphEdit& e) {
    std::vector<std::string> ids;
    for (const auto& [id, body] : node_index_) ids.emplace_back(id);
    std::sort(ids.begin(), ids.end());
    std::string hint;
    if (auto m = did_you_mean(e.node, ids)) hint = "did you mean '" + *m + "'?";
    fail_edit(doc_.where("/nodes", true),
              "cannot write " + describe(e) + ": the graph has no node '" + e.node + "'", hint);
  }

  void plan(const GraphEdit& e) {
    if (e.member != "params" && e.member != "position")
      fail_edit({doc_.file, 0, 0}, "cannot write member '" + e.member + "' of node '" + e.node +
                                       "': only \"params\" and \"position\" are edited");
    if (e.member == "params" && e.param.empty())
      fail_edit({doc_.file, 0, 0},
                "cannot write a parameter of node '" + e.node + "': the edit names none");
    if (e.member == "position" && !e.param.empty())
      fail_edit({doc_.file, 0, 0}, "cannot write the position of node '" + e.node +
                                       "': a position edit names no parameter ('" + e.param + "')");
    const Json* body = find_node(e.node);
    if (body == nullptr) fail_no_node(e);
    std::string node_pointer = pointer_child("/nodes", e.node);
    if (!body->is_object())
      fail_edit(doc_.where(node_pointer),
                "cannot write " + describe(e) + ": node '" + e.node + "' is not an object");
    auto [it, inserted] = nodes_.try_emplace(e.node);
    NodePlan& node = it->second;
    if (inserted) {
      node.body = body;
      node.pointer = node_pointer;
      node.has_params = doc_.value_span.count(pointer_child(node_pointer, "params")) > 0;
      node_order_.push_back(e.node);
    }
    std::string value_text;
    try {
      append_value(value_text, e.value, 0);
    } catch (const ValueError& error) {
      fail_edit(doc_.where(node_pointer, true),
                "cannot write " + describe(e) + ": " + error.message);
    }

    std::string member_pointer = pointer_child(node_pointer, e.member);
    if (e.member == "position") {
      if (doc_.value_span.count(member_pointer))
        replacements_[member_pointer] = std::move(value_text);
      else
        node.node_members.set("position", std::move(value_text));
      return;
    }
    if (!node.has_params) {
      node.node_members.set("params", {});  // written from new_params at the end
      node.new_params.set(e.param, std::move(value_text));
      return;
    }
    if (!body->at("params").is_object())
      fail_edit(
          doc_.where(member_pointer),
          "cannot write " + describe(e) + ": \"params\" of node '" + e.node + "' is not an object");
    std::string param_pointer = pointer_child(member_pointer, e.param);
    if (doc_.value_span.count(param_pointer))
      replacements_[param_pointer] = std::move(value_text);
    else
      node.new_params.set(e.param, std::move(value_text));
  }
};

}  // namespace

std::string json_value_text(const Json& value) {
  std::string out;
  try {
    append_value(out, value, 0);
  } catch (const ValueError& error) {
    fail_usage("graph-edit", "cannot write the value as JSON: " + error.message);
  }
  return out;
}

std::string apply_graph_edits(std::string_view text, const JsonDocument& doc,
                              const std::vector<GraphEdit>& edits) {
  return Editor(text, doc).apply(edits);
}

}  // namespace inkpass::graph
