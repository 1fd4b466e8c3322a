// Shuffle: rebuilds the channel list (Nuke's Shuffle): each output channel is a channel of
// `image`, a channel of `b` ("b.Z") or a constant number. A pure copy per row, so it has no
// SIMD kernel of its own: memcpy is already the bandwidth floor.

#include <algorithm>
#include <cstring>

#include "nodes/node_support.h"

namespace inkpass::nodes {

namespace {

bool valid_channel_name(const std::string& name) {
  if (name.empty()) return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.';
  });
}

class ShuffleNode : public graph::PixelNode {
 public:
  explicit ShuffleNode(const Params& p) : map_(p.json("map")) {}

  InferResult infer(const InferArgs& args) override {
    InferResult result;
    const ImageFormat& image = *args.inputs[0];
    ImageFormat out{image.width, image.height, {}};
    sources_.clear();
    if (map_.empty()) {  // the identity
      out.channels = image.channels;
      for (size_t c = 0; c < image.channels.size(); ++c) sources_.push_back({0, int(c), 0.0f});
    }
    for (const auto& [name, from] : map_.items()) {
      if (!valid_channel_name(name)) {
        result.problems.push_back(
            NodeProblem{"param-range",
                        "map: '" + name + "' is not a channel name (letters, digits, '_', '.')",
                        "map",
                        {},
                        {}});
        continue;
      }
      out.channels.push_back(name);
      if (from.is_number()) {
        sources_.push_back({-1, 0, from.get<float>()});
        continue;
      }
      if (!from.is_string()) {
        result.problems.push_back(NodeProblem{
            "param-type", "map: '" + name + "' must be a channel name or a number", "map", {}, {}});
        continue;
      }
      std::string channel = from.get<std::string>();
      int port = 0;
      if (channel.starts_with("b.")) {
        port = 1;
        channel = channel.substr(2);
        if (!args.inputs[1]) {
          result.problems.push_back(NodeProblem{"input-missing",
                                                "map: '" + name + "' takes '" +
                                                    from.get<std::string>() +
                                                    "', but input 'b' is not linked",
                                                "map",
                                                {},
                                                {}});
          continue;
        }
      }
      const ImageFormat& source = *args.inputs[size_t(port)];
      int index = source.channel_index(channel);
      if (index < 0) {
        std::string hint;
        if (auto m = graph::did_you_mean(channel, source.channels))
          hint = "did you mean '" + *m + "'?";
        result.problems.push_back(NodeProblem{
            "channel-missing",
            "map: '" + name + "' takes channel '" + channel + "', but input '" +
                (port ? "b" : "image") + "' has " + graph::describe_channels(source.channels),
            "map",
            {},
            hint});
        continue;
      }
      sources_.push_back({port, index, 0.0f});
    }
    std::vector<std::string> sorted = out.channels;
    std::sort(sorted.begin(), sorted.end());
    if (std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end())
      result.problems.push_back(
          NodeProblem{"param-range", "map names a channel twice", "map", {}, {}});
    result.outputs.push_back(out);
    return result;
  }

  void process_row(const RowArgs& args) const override {
    for (size_t c = 0; c < sources_.size(); ++c) {
      const Source& s = sources_[c];
      if (s.port < 0) {
        std::fill_n(args.outputs[c], args.width, s.value);
      } else {
        std::memcpy(args.outputs[c], args.inputs[s.port][s.channel],
                    sizeof(float) * size_t(args.width));
      }
    }
  }

 private:
  struct Source {
    int port;  // 0: image, 1: b, -1: the constant `value`
    int channel;
    float value;
  };
  Json map_;
  std::vector<Source> sources_;
};

}  // namespace

const NodeSpec& shuffle_spec() {
  static const NodeSpec spec{
      "Shuffle",
      "channel",
      "Builds a new channel list: {\"R\": \"Z\", \"G\": \"Z\", \"B\": \"Z\", \"A\": 1} shows depth "
      "as grey; \"b.X\" takes a channel of input b. An empty map copies image unchanged.",
      NodeKind::pixel,
      {InputSpec{"image", "Where channels come from by default.", false, 0, {}},
       InputSpec{"b", "Optional second source, named as \"b.<channel>\" in the map.", true, 0, {}}},
      {OutputSpec{"image", "The channels of map, in its order."}},
      {ParamSpec{"map",
                 ParamType::object,
                 Json::object(),
                 "Output channel -> source channel of image, \"b.<channel>\", or a number.",
                 0,
                 0,
                 {}}},
      [](const NodeSetup& setup) { return std::make_unique<ShuffleNode>(setup.params); }};
  return spec;
}

}  // namespace inkpass::nodes
