// ColorSpace: converts R,G,B between two OCIO colour spaces (OCIOColorSpace in Nuke). The
// transform is OCIO's own CPU processor (optimised, SIMD); with `unpremultiply`, colour is
// divided by A before and multiplied after, since non-linear transforms of premultiplied
// colour are wrong at soft edges.

#include <cstring>

#include "io/color.h"
#include "nodes/node_support.h"

namespace inkpass::nodes {

namespace {

class ColorSpaceNode : public graph::PixelNode {
 public:
  explicit ColorSpaceNode(const Params& p)
      : transform_(io::colorspace_transform(p.string("from"), p.string("to"))),
        unpremultiply_(p.boolean("unpremultiply")) {}

  InferResult infer(const InferArgs& args) override {
    const ImageFormat& in = *args.inputs[0];
    rgb_ = {in.channel_index("R"), in.channel_index("G"), in.channel_index("B")};
    alpha_ = in.channel_index("A");
    channel_count_ = in.channels.size();
    InferResult result;
    result.outputs.push_back(in);
    return result;
  }

  void process_row(const RowArgs& args) const override {
    const int width = args.width;
    for (size_t c = 0; c < channel_count_; ++c)
      std::memcpy(args.outputs[c], args.inputs[0][c], sizeof(float) * size_t(width));
    float* r = args.outputs[size_t(rgb_[0])];
    float* g = args.outputs[size_t(rgb_[1])];
    float* b = args.outputs[size_t(rgb_[2])];
    const float* a = alpha_ >= 0 ? args.inputs[0][alpha_] : nullptr;
    const bool divide = unpremultiply_ && a != nullptr;
    if (divide)
      for (int x = 0; x < width; ++x)
        if (a[x] > 0.0f) {
          r[x] /= a[x];
          g[x] /= a[x];
          b[x] /= a[x];
        }
    transform_.apply_rows(r, g, b, nullptr, width, 1, padded_width(width));
    if (divide)
      for (int x = 0; x < width; ++x)
        if (a[x] > 0.0f) {
          r[x] *= a[x];
          g[x] *= a[x];
          b[x] *= a[x];
        }
  }

 private:
  io::ColorTransform transform_;
  bool unpremultiply_;
  std::array<int, 3> rgb_{};
  int alpha_ = -1;
  size_t channel_count_ = 0;
};

}  // namespace

const NodeSpec& colorspace_spec() {
  static const NodeSpec spec{
      "ColorSpace",
      "colour",
      "Converts R,G,B from one OCIO colour space to another (names, aliases or roles of the "
      "config in force: --colorconfig, $OCIO, or the bundled one). Other channels pass through.",
      NodeKind::pixel,
      {InputSpec{"image", "The image; needs R, G and B.", false, 0, {"R", "G", "B"}}},
      {OutputSpec{"image", "The converted image."}},
      {ParamSpec{"from",
                 ParamType::string,
                 "scene_linear",
                 "The colour space the image is in.",
                 0,
                 0,
                 {}},
       ParamSpec{"to", ParamType::string, nullptr, "The colour space to convert to.", 0, 0, {}},
       ParamSpec{"unpremultiply",
                 ParamType::boolean,
                 true,
                 "Divide colour by A before the transform and multiply after.",
                 0,
                 0,
                 {}}},
      [](const NodeSetup& setup) { return std::make_unique<ColorSpaceNode>(setup.params); }};
  return spec;
}

}  // namespace inkpass::nodes
