// Mix: out = a (1 - t) + b t with t = mix * mask, a linear blend (Blender's Mix factor, Nuke's
// Dissolve) with an optional one-channel mask.

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "nodes/mix.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep
#include <hwy/highway.h>

HWY_BEFORE_NAMESPACE();
namespace inkpass::nodes::HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

void MixRow(const float* a, const float* b, const float* mask, float mix, float* out, int width) {
  const hn::ScalableTag<float> d;
  const auto factor = hn::Set(d, mix);
  for (int x = 0; x < width; x += int(hn::Lanes(d))) {
    auto t = mask ? hn::Mul(factor, hn::Load(d, mask + x)) : factor;
    // a (1 - t) + b t: exactly a at t = 0 and exactly b at t = 1 (a + (b - a) t is not).
    const auto keep = hn::Sub(hn::Set(d, 1.0f), t);
    hn::Store(hn::Add(hn::Mul(hn::Load(d, a + x), keep), hn::Mul(hn::Load(d, b + x), t)), d,
              out + x);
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
HWY_EXPORT(MixRow);

namespace kernels {
void mix_row_simd(const float* a, const float* b, const float* mask, float mix, float* out,
                  int width) {
  HWY_DYNAMIC_DISPATCH(MixRow)(a, b, mask, mix, out, width);
}
void mix_row_reference(const float* a, const float* b, const float* mask, float mix, float* out,
                       int width) {
  for (int x = 0; x < width; ++x) {
    float t = mask ? mix * mask[x] : mix;
    float keep = 1.0f - t;
    float from_a = a[x] * keep;
    float from_b = b[x] * t;
    out[x] = from_a + from_b;
  }
}
}  // namespace kernels

namespace {

class MixNode : public graph::PixelNode {
 public:
  explicit MixNode(float mix) : mix_(mix) {}

  InferResult infer(const InferArgs& args) override {
    InferResult result;
    b_channel_ = match_channels(*args.inputs[0], *args.inputs[1]);
    has_mask_ = args.inputs[2].has_value();
    result.outputs.push_back(*args.inputs[0]);
    return result;
  }

  void process_row(const RowArgs& args) const override {
    auto row = simd_enabled() ? kernels::mix_row_simd : kernels::mix_row_reference;
    const float* mask = has_mask_ ? args.inputs[2][0] : nullptr;
    for (size_t c = 0; c < b_channel_.size(); ++c) {
      const float* a = args.inputs[0][c];
      if (b_channel_[c] < 0) {
        std::memcpy(args.outputs[c], a, sizeof(float) * size_t(args.width));
      } else {
        row(a, args.inputs[1][b_channel_[c]], mask, mix_, args.outputs[c], args.width);
      }
    }
  }

 private:
  float mix_;
  bool has_mask_ = false;
  std::vector<int> b_channel_;
};

}  // namespace

const NodeSpec& mix_spec() {
  static const NodeSpec spec{
      "Mix",
      "merge",
      "Blends a towards b: a (1 - t) + b t with t = mix * mask. Channels of a that b lacks pass "
      "through; a one-channel b blends into every channel.",
      NodeKind::pixel,
      {InputSpec{"a", "The image at mix 0.", false, 0, {}},
       InputSpec{"b", "The image at mix 1.", false, 0, {}},
       InputSpec{"mask", "Optional one-channel mask that scales mix per pixel.", true, 1, {}}},
      {OutputSpec{"image", "The blend, with a's channels."}},
      {ParamSpec{
          "mix", ParamType::number, 0.5, "How far towards b: 0 gives a, 1 gives b.", 0.0, 1.0, {}}},
      [](const NodeSetup& setup) {
        return std::make_unique<MixNode>(float(setup.params.number("mix")));
      }};
  return spec;
}

}  // namespace inkpass::nodes
#endif
