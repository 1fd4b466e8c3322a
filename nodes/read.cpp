// Read: one EXR (or PNG/TIFF) per frame into the graph, split into AOV ports by the
// AOV table (core/aov.h: R,G,B,A; albedo.*; light.*; Z; N.*; P.*; UV.U,V; UVd.*;
// CryptoObject00.R; hull.A). `preset` blender reads Cycles' passes (light = DiffDir +
// DiffInd, method.md 1), and `channel_map` other renderers' names, by channel or by layer.
// Colour ports come into the OCIO config's scene_linear as the file says they are
// (io/color.h file_to_scene_linear). Only the channels of linked ports are decoded.

#include <algorithm>
#include <filesystem>
#include <map>
#include <optional>

#include "core/aov.h"
#include "core/text.h"
#include "io/color.h"
#include "io/frames.h"
#include "io/image_io.h"
#include "nodes/node_support.h"

namespace inkpass::nodes {

namespace {

struct PortChannels {
  const char* port;
  std::vector<std::pair<std::string, std::string>> channels;  // (port channel, file channel)
  std::vector<std::string> optional;                          // port channels that may be absent
  std::vector<std::string> legacy;  // per channel: an earlier inkpass's file name, or ""
  const char* doc;
  bool colour;  // R,G,B colour, converted into the config's scene_linear; else data
  Aov aov;
};

// One output port per AOV of the table (core/aov.h) that has one, in its order.
const std::vector<PortChannels>& aov_ports() {
  static const std::vector<PortChannels> ports = [] {
    std::vector<PortChannels> out;
    for (const AovSpec& spec : kAovTable) {
      if (!spec.port) continue;
      PortChannels port{spec.port, {}, {}, {}, spec.port_doc, !spec.data, spec.aov};
      const int count = spec.port_channel_count < 0 ? spec.channel_count : spec.port_channel_count;
      for (int c = 0; c < count; ++c) {
        port.channels.emplace_back(spec.channels[size_t(c)].port, spec.channels[size_t(c)].file);
        port.legacy.push_back(spec.channels[size_t(c)].legacy ? spec.channels[size_t(c)].legacy
                                                              : "");
      }
      if (spec.optional_channel) port.optional.push_back(spec.optional_channel);
      out.push_back(std::move(port));
    }
    return out;
  }();
  return ports;
}

// Whose names the file's channels have (Read's `preset`).
enum class Preset { inkpass, blender };

Preset preset_of(const std::string& name) {
  return name == "blender" ? Preset::blender : Preset::inkpass;
}

const char* preset_name(Preset preset) {
  return preset == Preset::blender ? "Blender's Cycles" : "inkpass";
}

// The file channels a port channel is read from: inkpass's own name, or Blender 3.4 Cycles'
// multilayer EXR passes in the view layer (Combined, DiffCol, Depth, Normal, Position, UV,
// CryptoObject00; light is Cbright as Cycles splits it, DiffDir + DiffInd: the diffuse
// light before the surface colour, method.md 1). Empty: the renderer has no such pass
// (Cycles has none for uvd and hull).
std::vector<std::string> preset_channels(Preset preset, const std::string& layer,
                                         std::string_view port, const std::string& channel,
                                         const std::string& inkpass_name) {
  if (preset == Preset::inkpass) return {inkpass_name};
  const std::string in = layer + ".";
  if (port == "beauty") return {in + "Combined." + channel};
  if (port == "albedo") return {in + "DiffCol." + channel};
  if (port == "light") return {in + "DiffDir." + channel, in + "DiffInd." + channel};
  if (port == "depth") return {in + "Depth.Z"};
  if (port == "normal") return {in + "Normal." + channel};
  if (port == "position") return {in + "Position." + channel};
  if (port == "uv") return {in + "UV." + channel};
  if (port == "id") return {in + "CryptoObject00.R"};
  return {};
}

class ReadNode : public graph::SourceNode {
 public:
  explicit ReadNode(const NodeSetup& setup) : setup_(setup), path_(setup.resolve_path("path")) {}

  InferResult infer(const InferArgs& args) override {
    InferResult result;
    const auto& ports = aov_ports();
    result.outputs.resize(ports.size() + 1);
    std::error_code ec;
    if (!std::filesystem::exists(path_, ec)) {
      // The engine has applied --missing-frame; the file went away since.
      result.problems.push_back(NodeProblem{
          "file-missing", path_ + " does not exist", "path", {}, {}, ExitCode::frame_failed});
      return result;
    }
    // Kept across compiles: the viewer compiles the graph again on every edit.
    io::ImageHeader header = io::read_header_kept(path_);
    const std::string& chosen = setup_.params.string("colorspace");
    if (!chosen.empty() && !io::is_known_colorspace(chosen))
      result.problems.push_back(NodeProblem{
          "param-range",
          "colorspace: the OCIO config has no colour space, alias or role '" + chosen + "'",
          "colorspace",
          {},
          "list the config's colour spaces with 'ociocheck', or leave it empty to take the "
          "file's own"});
    // An EXR's colour is converted here, port by port, so data layers never are; other
    // formats are converted as they are decoded (io/oiio_io.cpp).
    exr_colour_.reset();
    if (header.format == "openexr") {
      io::FileColour file{path_, {}, std::nullopt, true};
      if (auto it = header.metadata.find("oiio:ColorSpace"); it != header.metadata.end())
        if (auto* name = std::get_if<std::string>(&it->second)) file.declared = *name;
      if (auto it = header.metadata.find("chromaticities"); it != header.metadata.end())
        if (auto* c = std::get_if<Chromaticities>(&it->second)) file.primaries = *c;
      exr_colour_ = file;
    }
    std::map<std::string, bool, std::less<>> in_file;
    for (const auto& c : header.channels) in_file[c.name] = true;

    // channel_map: "port.channel" -> the file's name for it, or "port" -> a whole layer
    // ("beauty": "ViewLayer.Combined" is ViewLayer.Combined.R, .G, .B, .A).
    std::vector<std::string> file_names;
    for (const auto& c : header.channels) file_names.push_back(c.name);
    std::map<std::string, std::string> mapped;
    for (const auto& [key, value] : setup_.params.json("channel_map").items()) {
      size_t dot = key.find('.');
      std::string port = key.substr(0, dot);
      auto it =
          std::find_if(ports.begin(), ports.end(), [&](const auto& p) { return p.port == port; });
      const std::string channel = dot == std::string::npos ? std::string() : key.substr(dot + 1);
      bool known =
          it != ports.end() && (dot == std::string::npos ||
                                std::any_of(it->channels.begin(), it->channels.end(),
                                            [&](const auto& c) { return c.first == channel; }));
      if (!known || !value.is_string()) {
        result.problems.push_back(NodeProblem{
            "param-range",
            "channel_map: '" + key +
                "' must be \"<port>.<channel>\" of an AOV port (such as \"depth.Z\", "
                "\"normal.X\") mapped to a channel name, or \"<port>\" mapped to a layer "
                "(\"beauty\": \"ViewLayer.Combined\")",
            "channel_map",
            {},
            {}});
        continue;
      }
      std::vector<std::pair<std::string, std::string>> entries;  // (port.channel, file channel)
      if (dot == std::string::npos) {
        for (const auto& c : it->channels)
          entries.emplace_back(port + "." + c.first, value.get<std::string>() + "." + c.first);
      } else {
        entries.emplace_back(key, value.get<std::string>());
      }
      for (const auto& [entry, file_name] : entries) {
        if (!in_file.count(file_name)) {
          std::string hint;
          if (auto m = graph::did_you_mean(file_name, file_names))
            hint = "did you mean '" + *m + "'?";
          result.problems.push_back(NodeProblem{"channel-missing",
                                                "channel_map: '" + key + "' maps to '" + file_name +
                                                    "', which " + path_ + " does not have",
                                                "channel_map",
                                                {},
                                                hint});
        }
        mapped[entry] = file_name;
      }
    }

    const Preset preset = preset_of(setup_.params.string("preset"));
    const std::string& layer = setup_.params.string("view_layer");
    plan_.assign(ports.size() + 1, {});
    for (size_t p = 0; p < ports.size(); ++p) {
      ImageFormat& format = result.outputs[p];
      format.width = header.width;
      format.height = header.height;
      std::vector<std::string> missing;
      bool no_pass = false;  // the preset's renderer writes nothing for this port
      for (size_t c = 0; c < ports[p].channels.size(); ++c) {
        const auto& [name, inkpass_name] = ports[p].channels[c];
        auto m = mapped.find(std::string(ports[p].port) + "." + name);
        std::vector<std::string> sources =
            m != mapped.end() ? std::vector<std::string>{m->second}
                              : preset_channels(preset, layer, ports[p].port, name, inkpass_name);
        // A file an earlier inkpass wrote: UVd.dUdx.., before UVd took names Blender knows.
        const std::string& legacy = ports[p].legacy[c];
        if (m == mapped.end() && preset == Preset::inkpass && !legacy.empty() &&
            !in_file.count(inkpass_name) && in_file.count(legacy))
          sources = {legacy};
        const bool present =
            !sources.empty() && std::all_of(sources.begin(), sources.end(),
                                            [&](const std::string& f) { return in_file.count(f); });
        if (present) {
          format.channels.push_back(name);
          plan_[p].push_back({name, sources});
        } else if (std::find(ports[p].optional.begin(), ports[p].optional.end(), name) ==
                   ports[p].optional.end()) {
          no_pass = no_pass || sources.empty();
          if (!sources.empty()) missing.push_back(join(sources, " + "));
        }
      }
      if (no_pass) missing = {"pass for it (" + std::string(preset_name(preset)) + " writes none)"};
      if (!missing.empty()) {
        format.channels.clear();
        plan_[p].clear();
        if (args.outputs_used[p]) {
          // Not an error here: an optional input linked to this port reads as unlinked (the
          // engine says so, with what the node does instead); a required one fails there.
          result.unfed.push_back(
              {p, NodeProblem{"channel-missing",
                              "output '" + std::string(ports[p].port) + "' is linked, but " +
                                  path_ + " has no " + join(missing, ", "),
                              "path",
                              {},
                              "name the file's channels with \"channel_map\": { \"" +
                                  std::string(ports[p].port) + "\": \"<layer>\" } or { \"" +
                                  std::string(ports[p].port) + "." +
                                  ports[p].channels.front().first + "\": \"<file channel>\" }"}});
        }
      }
    }
    // "all": every channel under its file name.
    ImageFormat& all = result.outputs.back();
    all.width = header.width;
    all.height = header.height;
    for (const auto& c : header.channels) {
      all.channels.push_back(c.name);
      plan_.back().push_back({c.name, {c.name}});
    }
    return result;
  }

  void hash_extra(Hasher& h) const override {
    std::error_code ec;
    h.text(path_);
    h.value(uint64_t(std::filesystem::file_size(path_, ec)));
    auto time = std::filesystem::last_write_time(path_, ec);
    h.value(int64_t(time.time_since_epoch().count()));
  }

  std::vector<std::string> files_read() const override { return {path_}; }

  // A port's AOV says how its proxy samples (core/aov.h); "all" goes by the file's channel
  // names.
  ProxySample proxy_sample(int port, const std::string& channel) const override {
    const auto& ports = aov_ports();
    if (size_t(port) < ports.size()) return inkpass::proxy_sample(ports[size_t(port)].aov);
    return proxy_sample_of_channel(channel);
  }

  void run(const RunArgs& args) const override {
    io::ReadOptions options;
    const std::string& chosen = setup_.params.string("colorspace");
    if (!exr_colour_) options.input_colorspace = chosen;
    std::map<std::string, int> uses;  // readers of each file channel
    for (size_t p = 0; p < plan_.size(); ++p)
      if (args.outputs[p])
        for (const auto& entry : plan_[p])
          for (const auto& file_name : entry.files)
            if (uses[file_name]++ == 0) options.channels.push_back(file_name);
    // The outputs' planes are replaced by the decoded ones: freed first, so the decode can
    // take their memory (core/image.h's recycling) rather than map more beside it.
    for (size_t p = 0; p < plan_.size(); ++p)
      if (args.outputs[p])
        for (const auto& entry : plan_[p]) args.outputs[p]->plane(entry.name) = Plane();
    Image decoded = io::read_image(path_, options);
    if (decoded.width() != args.outputs[first_used(args)]->width() ||
        decoded.height() != args.outputs[first_used(args)]->height())
      fail_malformed(path_, "file-changed", "the file changed size between compile and read");
    for (size_t p = 0; p < plan_.size(); ++p) {
      if (!args.outputs[p]) continue;
      for (const auto& entry : plan_[p]) {
        // The last reader of a file channel takes its plane; earlier ones copy it. A channel
        // of several passes (Cycles' DiffDir + DiffInd) is their sum.
        auto take = [&](const std::string& file_name) {
          Plane& source = decoded.plane(file_name);
          return --uses[file_name] == 0 ? std::move(source) : Plane(source);
        };
        Plane sum = take(entry.files.front());
        for (size_t f = 1; f < entry.files.size(); ++f) {
          const Plane more = take(entry.files[f]);
          for (int y = 0; y < sum.height(); ++y) {
            float* row = sum.row(y);
            const float* add = more.row(y);
            for (int x = 0; x < sum.width(); ++x) row[x] += add[x];
          }
        }
        args.outputs[p]->plane(entry.name) = std::move(sum);
      }
    }
    if (!exr_colour_) return;
    const io::ColorTransform to_linear = io::file_to_scene_linear(chosen, *exr_colour_);
    if (to_linear.is_noop()) return;
    const auto& ports = aov_ports();
    for (size_t p = 0; p < ports.size(); ++p) {
      Image* out = args.outputs[p];
      if (!out || !ports[p].colour) continue;
      Plane *r = out->find("R"), *g = out->find("G"), *b = out->find("B");
      if (r && g && b) to_linear.apply(*r, *g, *b);
    }
  }

 private:
  NodeSetup setup_;
  std::string path_;
  struct PortChannel {
    std::string name;                // on the port
    std::vector<std::string> files;  // the file channels it is (their sum when several)
  };
  std::vector<std::vector<PortChannel>> plan_;  // per port
  std::optional<io::FileColour> exr_colour_;    // what an EXR says of its colour

  static size_t first_used(const RunArgs& args) {
    for (size_t p = 0; p < args.outputs.size(); ++p)
      if (args.outputs[p]) return p;
    return 0;
  }
};

std::vector<OutputSpec> read_outputs() {
  std::vector<OutputSpec> outputs;
  for (const auto& p : aov_ports()) outputs.push_back(OutputSpec{p.port, p.doc});
  outputs.push_back(OutputSpec{"all", "Every channel of the file, under its full name."});
  return outputs;
}

}  // namespace

const NodeSpec& read_spec() {
  static const NodeSpec spec{
      "Read",
      "input/output",
      "Reads one image per frame (EXR AOVs, or PNG/JPEG/TIFF colour) and splits it into AOV "
      "ports. Unlinked ports cost nothing.",
      NodeKind::source,
      {},
      read_outputs(),
      {ParamSpec{"path",
                 ParamType::path,
                 nullptr,
                 "The file; relative to the graph file, frame tokens (####, @, %04d) allowed.",
                 0,
                 0,
                 {}},
       ParamSpec{"channel_map",
                 ParamType::object,
                 Json::object(),
                 "\"<port>.<channel>\": \"<file channel>\" for files from other renderers, e.g. "
                 "{\"depth.Z\": \"ViewLayer.Depth.Z\"}.",
                 0,
                 0,
                 {}},
       ParamSpec{"preset",
                 ParamType::choice,
                 "inkpass",
                 "Whose channel names the file has: inkpass (its own render) or blender (a "
                 "Cycles multilayer EXR: Combined, DiffCol, DiffDir + DiffInd as light, Depth, "
                 "Normal, Position, UV, CryptoObject00; no uvd or hull). channel_map overrides "
                 "single channels.",
                 0,
                 0,
                 {"inkpass", "blender"}},
       ParamSpec{"view_layer",
                 ParamType::string,
                 "ViewLayer",
                 "The Blender view layer whose passes preset blender reads.",
                 0,
                 0,
                 {}},
       ParamSpec{"colorspace",
                 ParamType::string,
                 "",
                 "The OCIO colour space of the file's colour (beauty, albedo, light), converted "
                 "to the config's scene_linear. Empty: the file's own oiio:ColorSpace or EXR "
                 "chromaticities, then the config's file rules, then its roles.",
                 0,
                 0,
                 {}}},
      [](const NodeSetup& setup) { return std::make_unique<ReadNode>(setup); }};
  return spec;
}

}  // namespace inkpass::nodes
