// Grade: Nuke's Grade with blackpoint 0 and whitepoint 1,
//   v = (gain - lift) * in + lift + offset,  out = v^(1/gamma) where v > 0, else v,
// per colour channel (lift, gain, gamma and offset are RGB(A) colours).

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "nodes/grade.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep
#include <hwy/highway.h>
// After highway.h: it is re-included once per target.
#include "nodes/kernels.h"
#include "nodes/simd_pow-inl.h"

HWY_BEFORE_NAMESPACE();
namespace inkpass::nodes::HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

void GradeRow(const float* in, kernels::GradeChannel g, float* out, int width) {
  const hn::ScalableTag<float> d;
  const auto scale = hn::Set(d, g.scale);
  const auto add = hn::Set(d, g.add);
  const auto zero = hn::Zero(d);
  const bool apply_gamma = g.inverse_gamma != 1.0f;
  const auto inverse_gamma = hn::Set(d, g.inverse_gamma);
  for (int x = 0; x < width; x += int(hn::Lanes(d))) {
    auto v = hn::Add(hn::Mul(scale, hn::Load(d, in + x)), add);
    if (apply_gamma) {
      // v^(1/gamma); lanes <= 0 keep v.
      v = hn::IfThenElse(hn::Gt(v, zero), PowerOfPositive(d, v, inverse_gamma), v);
    }
    hn::Store(v, d, out + x);
  }
}

}  // namespace inkpass::nodes::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
#include <cmath>
#include <cstring>

#include "core/simd.h"
#include "nodes/node_support.h"

namespace inkpass::nodes {
HWY_EXPORT(GradeRow);

namespace kernels {
void grade_row_simd(const float* in, GradeChannel g, float* out, int width) {
  HWY_DYNAMIC_DISPATCH(GradeRow)(in, g, out, width);
}
void grade_row_reference(const float* in, GradeChannel g, float* out, int width) {
  for (int x = 0; x < width; ++x) {
    float product = g.scale * in[x];
    float v = product + g.add;
    if (g.inverse_gamma != 1.0f && v > 0.0f) v = std::pow(v, g.inverse_gamma);
    out[x] = v;
  }
}
}  // namespace kernels

namespace {

class GradeNode : public graph::PixelNode {
 public:
  explicit GradeNode(const Params& p)
      : lift_(p.color("lift")),
        gain_(p.color("gain")),
        gamma_(p.color("gamma")),
        offset_(p.color("offset")),
        channels_(p.string("channels")),
        unpremultiply_(p.boolean("unpremultiply")) {}

  InferResult infer(const InferArgs& args) override {
    const ImageFormat& in = *args.inputs[0];
    component_.assign(in.channels.size(), -1);
    alpha_ = in.channel_index("A");
    for (size_t c = 0; c < in.channels.size(); ++c) {
      const std::string& name = in.channels[c];
      if (channels_ == "all") {
        component_[c] = name == "A" ? 3 : int(std::min<size_t>(c, 2));
      } else if (name == "R" || name == "G" || name == "B") {
        component_[c] = name == "R" ? 0 : name == "G" ? 1 : 2;
      } else if (name == "A" && channels_ == "rgba") {
        component_[c] = 3;
      }
    }
    InferResult result;
    bool any = false;
    for (int k : component_) any = any || k >= 0;
    if (!any)
      result.problems.push_back(
          NodeProblem{"channel-missing",
                      "input 'image' has channels " + graph::describe_channels(in.channels) +
                          ", none of which channels '" + channels_ + "' grades",
                      "channels",
                      {},
                      "use \"channels\": \"all\""});
    result.outputs.push_back(in);
    return result;
  }

  void process_row(const RowArgs& args) const override {
    auto row = simd_enabled() ? kernels::grade_row_simd : kernels::grade_row_reference;
    const int width = args.width;
    const float* alpha = alpha_ >= 0 ? args.inputs[0][alpha_] : nullptr;
    const bool divide = unpremultiply_ && alpha != nullptr;
    for (size_t c = 0; c < component_.size(); ++c) {
      const float* in = args.inputs[0][c];
      float* out = args.outputs[c];
      int k = component_[c];
      if (k < 0 || (divide && int(c) == alpha_)) {
        std::memcpy(out, in, sizeof(float) * size_t(width));
        continue;
      }
      kernels::GradeChannel g{gain_[size_t(k)] - lift_[size_t(k)],
                              lift_[size_t(k)] + offset_[size_t(k)], 1.0f / gamma_[size_t(k)]};
      if (!divide) {
        row(in, g, out, width);
        continue;
      }
      // Grade the unpremultiplied colour, then premultiply again; alpha 0 stays as it is.
      for (int x = 0; x < width; ++x) out[x] = alpha[x] > 0.0f ? in[x] / alpha[x] : in[x];
      row(out, g, out, width);
      for (int x = 0; x < width; ++x)
        if (alpha[x] > 0.0f) out[x] *= alpha[x];
    }
  }

 private:
  std::array<float, 4> lift_, gain_, gamma_, offset_;
  std::string channels_;
  bool unpremultiply_;
  std::vector<int> component_;  // per channel: the colour component applied, or -1
  int alpha_ = -1;
};

}  // namespace

const NodeSpec& grade_spec() {
  static const NodeSpec spec{
      "Grade",
      "colour",
      "Nuke's Grade (blackpoint 0, whitepoint 1): (gain - lift) * in + lift + offset, then "
      "^(1/gamma) where positive. Each of lift, gain, gamma, offset is one number or an RGB(A) "
      "colour.",
      NodeKind::pixel,
      {InputSpec{"image", "The image to grade.", false, 0, {}}},
      {OutputSpec{"image", "The graded image, with the input's channels."}},
      {ParamSpec{"lift", ParamType::color, 0.0, "Black is raised to this.", -1e6, 1e6, {}},
       ParamSpec{"gain", ParamType::color, 1.0, "White is scaled to this.", -1e6, 1e6, {}},
       ParamSpec{
           "gamma", ParamType::color, 1.0, "Midtone curve: above 1 brightens.", 0.01, 100, {}},
       ParamSpec{"offset", ParamType::color, 0.0, "Added to every value.", -1e6, 1e6, {}},
       ParamSpec{"channels",
                 ParamType::choice,
                 "rgb",
                 "Which channels: rgb (R,G,B), rgba (and A with the 4th components), all (every "
                 "channel, by position, the 4th components for A).",
                 0,
                 0,
                 {"rgb", "rgba", "all"}},
       ParamSpec{"unpremultiply",
                 ParamType::boolean,
                 false,
                 "Divide by A before grading and multiply after (for gamma on premultiplied "
                 "colour).",
                 0,
                 0,
                 {}}},
      [](const NodeSetup& setup) { return std::make_unique<GradeNode>(setup.params); }};
  return spec;
}

}  // namespace inkpass::nodes
#endif
