// inkpass convert: one image file to another, as oiiotool IN -o OUT does: EXR layers to a
// viewable PNG through the OCIO display transform, or EXR to EXR with other channel types
// and compression. Data layers (--data) are written as they are, never colour-converted.

#include <iostream>
#include <memory>

#include "app/commands.h"
#include "core/diagnostics.h"
#include "io/atomic_file.h"
#include "io/image_io.h"

namespace inkpass::app {
namespace {

struct Options {
  std::string input, output;
  std::string layer;
  std::vector<std::string> channels;
  std::string compression = "zip";
  std::string type = "half";
  std::string display, view;
  bool data = false;
  int bits = 8;
};

io::PixelType parse_type(const std::string& t) {
  if (t == "half") return io::PixelType::half;
  if (t == "float") return io::PixelType::float32;
  fail_usage("pixel-type", "unknown channel type '" + t + "'", "choose half or float");
}

int run_convert(const Options& o) {
  io::refuse_writing_over_inputs(o.output, {o.input});
  io::ReadOptions read;
  std::vector<std::string> rename;  // output names, parallel to read.channels
  if (!o.layer.empty()) {
    // A layer is shown as the image: "light" -> light.R, light.G, light.B (and A if any).
    const io::ImageHeader h = io::read_header(o.input);
    for (const auto& c : h.channels) {
      if (layer_of(c.name) == o.layer) {
        read.channels.push_back(c.name);
        rename.emplace_back(base_of(c.name));
      }
    }
    if (read.channels.empty()) {
      throw Failure({Severity::error,
                     "layer-missing",
                     "the file has no layer '" + o.layer + "'",
                     {o.input},
                     "list its layers with 'inkpass info " + o.input + "'"},
                    ExitCode::malformed_input);
    }
  } else {
    read.channels = o.channels;
    rename = o.channels;
  }
  Image in = io::read_image(o.input, read);
  Image out(in.width(), in.height());
  out.metadata() = in.metadata();
  const auto names = in.channel_names();
  for (size_t i = 0; i < names.size(); ++i) {
    out.add_channel(rename.empty() ? names[i] : rename[i]) = in.plane(names[i]);
  }
  io::WriteOptions write;
  write.compression = io::parse_compression(o.compression);
  write.default_type = parse_type(o.type);
  write.data = o.data;
  write.display = o.display;
  write.view = o.view;
  write.bits = o.bits;
  size_t non_finite = 0;
  write.non_finite_pixels = &non_finite;
  io::write_image(out, o.output, write);
  if (non_finite > 0)
    std::cerr << "inkpass: warning[non-finite-pixels]: " << o.input << ": " << non_finite
              << " pixel" << (non_finite == 1 ? "" : "s") << " held NaN or infinite values, which '"
              << o.output << "' cannot store: NaN written as 0, infinities clamped\n";
  std::cout << "Saved: '" << o.output << "'\n";
  return int(ExitCode::ok);
}

}  // namespace

Subcommand add_convert_command(CLI::App& root) {
  auto o = std::make_shared<Options>();
  CLI::App* cli = root.add_subcommand(
      "convert", "Convert an image: EXR layers to PNG/JPEG/TIFF through OCIO, or EXR to EXR");
  cli->add_option("input", o->input, "Input image")->required();
  cli->add_option("output", o->output, "Output image; the format follows the extension")
      ->required();
  auto* layer = cli->add_option("--layer", o->layer,
                                "Write this layer's channels as the image (light.R,G,B -> R,G,B)");
  cli->add_option("--channels", o->channels, "Write only these channels (comma-separated)")
      ->delimiter(',')
      ->excludes(layer);
  cli->add_option("--compression", o->compression,
                  "EXR compression: none, zip, zips, piz, dwaa, rle")
      ->capture_default_str();
  cli->add_option("--type", o->type, "EXR channel type: half or float")->capture_default_str();
  cli->add_option("--display", o->display,
                  "OCIO display for PNG/JPEG/TIFF (default: the config's)");
  cli->add_option("--view", o->view, "OCIO view for PNG/JPEG/TIFF (default: the display's)");
  cli->add_flag("--data", o->data,
                "Write values as they are, with no colour transform (masks, data)");
  cli->add_option("--bits", o->bits, "Bits per channel for PNG/TIFF: 8 or 16")
      ->check(CLI::IsMember({8, 16}))
      ->capture_default_str();
  return {cli, [o] { return run_convert(*o); }};
}

}  // namespace inkpass::app
