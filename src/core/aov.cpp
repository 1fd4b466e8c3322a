#include "core/aov.h"

namespace inkpass {

std::string aov_description(const AovSpec& spec) {
  return std::string(spec.meaning) + "; no hit: " + spec.no_hit_text;
}

const AovSpec* find_aov(std::string_view name) {
  for (const AovSpec& spec : kAovTable)
    if (name == spec.name) return &spec;
  return nullptr;
}

namespace {

// The AOV whose EXR channels include `file_channel` ("N.X", or an earlier inkpass's name for
// it), or nullptr.
const AovSpec* find_aov_of_channel(std::string_view file_channel) {
  for (const AovSpec& spec : kAovTable)
    for (int c = 0; c < spec.channel_count; ++c) {
      const AovChannel& channel = spec.channels[size_t(c)];
      if (file_channel == channel.file || (channel.legacy && file_channel == channel.legacy))
        return &spec;
    }
  return nullptr;
}

}  // namespace

ProxySample proxy_sample_of_channel(std::string_view file_channel) {
  if (const AovSpec* aov = find_aov_of_channel(file_channel)) return proxy_sample(aov->aov);
  if (file_channel.find("CryptoObject") != std::string_view::npos) return ProxySample::nearest;
  const size_t dot = file_channel.rfind('.');
  const std::string_view last =
      dot == std::string_view::npos ? file_channel : file_channel.substr(dot + 1);
  return last == "R" || last == "G" || last == "B" || last == "A" ? ProxySample::average
                                                                  : ProxySample::nearest;
}

std::string aov_markdown_table() {
  std::string out =
      "| `--aovs` | channels | type | data | content | where nothing is hit |\n"
      "|---|---|---|---|---|---|\n";
  for (const AovSpec& spec : kAovTable) {
    std::string channels;
    if (spec.aov == Aov::id) {
      channels = "CryptoObject00..02.R,G,B,A";  // Cryptomatte's three layers of two ranks
    } else {
      // "albedo.R,G,B": the layer once, then the base names; a new layer starts a new group.
      std::string_view layer;
      for (int c = 0; c < spec.channel_count; ++c) {
        const std::string_view name = spec.channels[size_t(c)].file;
        const size_t dot = name.rfind('.');
        const std::string_view this_layer =
            dot == std::string_view::npos ? std::string_view() : name.substr(0, dot);
        if (c > 0) channels += this_layer == layer ? "," : " ";
        channels += c > 0 && this_layer == layer && dot != std::string_view::npos
                        ? name.substr(dot + 1)
                        : name;
        layer = this_layer;
      }
    }
    out += "| `" + std::string(spec.name) + "`" + (spec.in_default_set ? "" : " (not default)") +
           " | `" + channels + "` | " + (spec.float_storage ? "float" : "half") + " | " +
           (spec.data ? "yes" : "") + " | " + spec.meaning + " | " + spec.no_hit_text + " |\n";
  }
  return out;
}

}  // namespace inkpass
