// Constant: every pixel one colour (Nuke's Constant), for backgrounds, paper and masks.
// Its size is the graph's (the first source's) unless `size` says otherwise.

#include <algorithm>

#include "core/parallel.h"
#include "nodes/node_support.h"

namespace inkpass::nodes {

namespace {

class ConstantNode : public graph::SourceNode {
 public:
  explicit ConstantNode(const Params& p)
      : color_(p.color("color")), channels_(p.string("channels")), size_(p.size("size")) {}

  InferResult infer(const InferArgs& args) override {
    InferResult result;
    ImageFormat out;
    out.width = size_[0] > 0 ? size_[0] : args.graph_width;
    out.height = size_[1] > 0 ? size_[1] : args.graph_height;
    if (channels_ == "rgba") out.channels = {"R", "G", "B", "A"};
    if (channels_ == "rgb") out.channels = {"R", "G", "B"};
    if (channels_ == "a") out.channels = {"A"};
    // While the graph's sources are inferred the graph has no size yet; say nothing then.
    bool graph_known = args.graph_width > 0;
    if (out.width <= 0 && graph_known)
      result.problems.push_back(NodeProblem{"resolution-unknown",
                                            "size [0, 0] follows the graph's size, but the graph "
                                            "reads no image to take it from",
                                            "size",
                                            {},
                                            "set \"size\": [width, height]"});
    result.outputs.push_back(out);
    return result;
  }

  void run(const RunArgs& args) const override {
    Image& out = *args.outputs[0];
    for (auto& channel : out.channels()) {
      float value = channel.name == "A"   ? color_[3]
                    : channel.name == "R" ? color_[0]
                    : channel.name == "G" ? color_[1]
                                          : color_[2];
      Plane& plane = channel.plane;
      parallel_rows(0, plane.height(), kDefaultRowsPerTask, [&](int y0, int y1) {
        for (int y = y0; y < y1; ++y) std::fill_n(plane.row(y), plane.width(), value);
      });
    }
  }

 private:
  std::array<float, 4> color_;
  std::string channels_;
  std::array<int, 2> size_;
};

}  // namespace

const NodeSpec& constant_spec() {
  static const NodeSpec spec{
      "Constant",
      "input/output",
      "An image of one colour: a background, paper, or a mask of 1s.",
      NodeKind::source,
      {},
      {OutputSpec{"image", "The constant image."}},
      {ParamSpec{
           "color",
           ParamType::color,
           Json::array({0.0, 0.0, 0.0, 0.0}),
           "The colour, premultiplied scene-linear [R, G, B, A] (or one number: grey, A = 1).",
           -1e6,
           1e6,
           {}},
       ParamSpec{"channels",
                 ParamType::choice,
                 "rgba",
                 "Which channels the image has.",
                 0,
                 0,
                 {"rgba", "rgb", "a"}},
       ParamSpec{"size",
                 ParamType::size,
                 Json::array({0, 0}),
                 "[width, height] in pixels; [0, 0] takes the size of the graph's first image.",
                 0,
                 32768,
                 {}}},
      [](const NodeSetup& setup) { return std::make_unique<ConstantNode>(setup.params); }};
  return spec;
}

}  // namespace inkpass::nodes
