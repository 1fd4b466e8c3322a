#include "graph/node.h"

#include <algorithm>
#include <filesystem>
#include <stdexcept>

#include "io/frames.h"

namespace inkpass::graph {

const char* to_string(NodeKind kind) {
  switch (kind) {
    case NodeKind::source:
      return "source";
    case NodeKind::pixel:
      return "pixel";
    case NodeKind::stencil:
      return "stencil";
    case NodeKind::sink:
      return "sink";
  }
  return "?";
}

const char* to_string(ParamType type) {
  switch (type) {
    case ParamType::boolean:
      return "boolean";
    case ParamType::integer:
      return "integer";
    case ParamType::number:
      return "number";
    case ParamType::string:
      return "string";
    case ParamType::choice:
      return "choice";
    case ParamType::color:
      return "color";
    case ParamType::size:
      return "size";
    case ParamType::path:
      return "path";
    case ParamType::object:
      return "object";
  }
  return "?";
}

int ImageFormat::channel_index(std::string_view name) const {
  for (size_t i = 0; i < channels.size(); ++i)
    if (channels[i] == name) return int(i);
  return -1;
}

std::string describe_channels(const std::vector<std::string>& channels) {
  std::string out;
  for (const auto& c : channels) {
    if (!out.empty()) out += ',';
    out += c;
  }
  return out.empty() ? "none" : out;
}

std::array<float, 4> Params::color(const std::string& name) const {
  const Json& v = values_.at(name);
  if (v.is_number()) {
    float g = v.get<float>();
    return {g, g, g, 1.0f};
  }
  std::array<float, 4> c{0, 0, 0, 1};
  for (size_t i = 0; i < v.size() && i < 4; ++i) c[i] = v[i].get<float>();
  return c;
}

std::array<int, 2> Params::size(const std::string& name) const {
  const Json& v = values_.at(name);
  return {v.at(0).get<int>(), v.at(1).get<int>()};
}

std::string NodeSetup::resolve_path(const std::string& param, int for_frame) const {
  std::filesystem::path p(io::expand_frame_pattern(params.string(param), for_frame));
  if (p.is_relative() && !graph_dir.empty()) p = std::filesystem::path(graph_dir) / p;
  return p.lexically_normal().string();
}

const ParamSpec* NodeSpec::find_param(std::string_view name) const {
  for (const auto& p : params)
    if (p.name == name) return &p;
  return nullptr;
}

int NodeSpec::input_index(std::string_view name) const {
  for (size_t i = 0; i < inputs.size(); ++i)
    if (inputs[i].name == name) return int(i);
  return -1;
}

int NodeSpec::output_index(std::string_view name) const {
  for (size_t i = 0; i < outputs.size(); ++i)
    if (outputs[i].name == name) return int(i);
  return -1;
}

void Registry::add(const NodeSpec& spec) {
  if (find(spec.type) != nullptr)
    throw std::logic_error("node type registered twice: " + spec.type);
  specs_.push_back(&spec);
}

const NodeSpec* Registry::find(std::string_view type) const {
  for (const NodeSpec* s : specs_)
    if (s->type == type) return s;
  return nullptr;
}

namespace {

// Case-insensitive edit distance with adjacent transpositions (optimal string alignment,
// as git's and clang's suggestions count): "blur" suggests "Blur", and "Raed" is one edit
// from "Read" (two for plain Levenshtein, a tie with "Add").
size_t edit_distance(std::string_view a, std::string_view b) {
  auto lower = [](char c) { return char(c >= 'A' && c <= 'Z' ? c - 'A' + 'a' : c); };
  std::vector<size_t> before(b.size() + 1), previous(b.size() + 1), current(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) previous[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    current[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const bool same = lower(a[i - 1]) == lower(b[j - 1]);
      current[j] =
          std::min({previous[j] + 1, current[j - 1] + 1, previous[j - 1] + (same ? 0 : 1)});
      if (i > 1 && j > 1 && lower(a[i - 1]) == lower(b[j - 2]) &&
          lower(a[i - 2]) == lower(b[j - 1]))
        current[j] = std::min(current[j], before[j - 2] + 1);
    }
    std::swap(before, previous);
    std::swap(previous, current);
  }
  return previous[b.size()];
}

}  // namespace

std::optional<std::string> did_you_mean(std::string_view word,
                                        const std::vector<std::string>& candidates) {
  auto lower = [](std::string_view s) {
    std::string out(s);
    for (auto& c : out) c = char(std::tolower(static_cast<unsigned char>(c)));
    return out;
  };
  // A prefix of a longer name ("sigma" for "sigma_px") is the likeliest meaning.
  for (const auto& c : candidates)
    if (word.size() >= 3 && c.size() > word.size() && lower(c).starts_with(lower(word))) return c;
  std::optional<std::string> best;
  size_t best_distance = std::max<size_t>(2, word.size() / 3) + 1;
  for (const auto& c : candidates) {
    size_t d = edit_distance(word, c);
    if (d < best_distance) {
      best_distance = d;
      best = c;
    }
  }
  return best;
}

}  // namespace inkpass::graph
