// Over: out = fg + bg * (1 - fg.A), Porter & Duff's "over" on premultiplied colour (Nuke's
// Merge "over"): ink lines over the shaded image.

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "nodes/over.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep
#include <hwy/highway.h>

HWY_BEFORE_NAMESPACE();
namespace inkpass::nodes::HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

void OverRow(const float* fg, const float* fg_alpha, const float* bg, float* out, int width) {
  const hn::ScalableTag<float> d;
  const auto one = hn::Set(d, 1.0f);
  for (int x = 0; x < width; x += int(hn::Lanes(d))) {
    const auto transmit = hn::Sub(one, hn::Load(d, fg_alpha + x));
    hn::Store(hn::Add(hn::Load(d, fg + x), hn::Mul(hn::Load(d, bg + x), transmit)), d, out + x);
  }
}

}  // namespace inkpass::nodes::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
#include <cstring>

#include "core/simd.h"
#include "nodes/kernels.h"
#include "nodes/node_support.h"

namespace inkpass::nodes {
HWY_EXPORT(OverRow);

namespace kernels {
void over_row_simd(const float* fg, const float* fg_alpha, const float* bg, float* out, int width) {
  HWY_DYNAMIC_DISPATCH(OverRow)(fg, fg_alpha, bg, out, width);
}
void over_row_reference(const float* fg, const float* fg_alpha, const float* bg, float* out,
                        int width) {
  for (int x = 0; x < width; ++x) {
    float transmit = 1.0f - fg_alpha[x];
    float behind = bg[x] * transmit;
    out[x] = fg[x] + behind;
  }
}
}  // namespace kernels

namespace {

// Output channels: bg's, then fg's that bg lacks. A channel only fg has is fg over 0; one
// only bg has is bg held out by fg's alpha.
class OverNode : public graph::PixelNode {
 public:
  InferResult infer(const InferArgs& args) override {
    const ImageFormat& fg = *args.inputs[0];
    const ImageFormat& bg = *args.inputs[1];
    ImageFormat out = bg;
    for (const auto& c : fg.channels)
      if (out.channel_index(c) < 0) out.channels.push_back(c);
    fg_alpha_ = fg.channel_index("A");
    fg_channel_.clear();
    bg_channel_.clear();
    for (const auto& c : out.channels) {
      fg_channel_.push_back(fg.channel_index(c));
      bg_channel_.push_back(bg.channel_index(c));
    }
    InferResult result;
    result.outputs.push_back(out);
    return result;
  }

  void process_row(const RowArgs& args) const override {
    const bool simd = simd_enabled();
    const float* alpha = args.inputs[0][fg_alpha_];
    const size_t bytes = sizeof(float) * size_t(args.width);
    for (size_t c = 0; c < fg_channel_.size(); ++c) {
      float* out = args.outputs[c];
      if (fg_channel_[c] >= 0 && bg_channel_[c] >= 0) {
        const float* fg = args.inputs[0][fg_channel_[c]];
        const float* bg = args.inputs[1][bg_channel_[c]];
        (simd ? kernels::over_row_simd : kernels::over_row_reference)(fg, alpha, bg, out,
                                                                      args.width);
      } else if (fg_channel_[c] >= 0) {
        std::memcpy(out, args.inputs[0][fg_channel_[c]], bytes);
      } else {
        // bg * (1 - A): the same kernel with a zero foreground, which is exact.
        const float* bg = args.inputs[1][bg_channel_[c]];
        std::memset(out, 0, bytes);
        (simd ? kernels::over_row_simd : kernels::over_row_reference)(out, alpha, bg, out,
                                                                      args.width);
      }
    }
  }

 private:
  int fg_alpha_ = -1;
  std::vector<int> fg_channel_, bg_channel_;
};

}  // namespace

const NodeSpec& over_spec() {
  static const NodeSpec spec{
      "Over",
      "merge",
      "fg over bg: fg + bg * (1 - fg.A), on premultiplied colour (Porter-Duff). The output has "
      "bg's channels and then any that only fg has.",
      NodeKind::pixel,
      {InputSpec{"fg", "The foreground, premultiplied; needs an alpha channel A.", false, 0, {"A"}},
       InputSpec{"bg", "The background.", false, 0, {}}},
      {OutputSpec{"image", "The composite."}},
      {},
      [](const NodeSetup&) { return std::make_unique<OverNode>(); }};
  return spec;
}

}  // namespace inkpass::nodes
#endif
