// Screen: out = a + b - a * b per channel (Nuke's Merge "screen"): brightens like two
// projected slides, and never exceeds 1 for inputs in [0, 1].

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "nodes/screen.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep
#include <hwy/highway.h>

HWY_BEFORE_NAMESPACE();
namespace inkpass::nodes::HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

void ScreenRow(const float* a, const float* b, float* out, int width) {
  const hn::ScalableTag<float> d;
  for (int x = 0; x < width; x += int(hn::Lanes(d))) {
    const auto va = hn::Load(d, a + x);
    const auto vb = hn::Load(d, b + x);
    // (a + b) - a * b, rounded as the reference rounds it (no fused multiply-add).
    hn::Store(hn::Sub(hn::Add(va, vb), hn::Mul(va, vb)), d, out + x);
  }
}

}  // namespace inkpass::nodes::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
#include "nodes/kernels.h"
#include "nodes/node_support.h"

namespace inkpass::nodes {
HWY_EXPORT(ScreenRow);

namespace kernels {
void screen_row_simd(const float* a, const float* b, float* out, int width) {
  HWY_DYNAMIC_DISPATCH(ScreenRow)(a, b, out, width);
}
void screen_row_reference(const float* a, const float* b, float* out, int width) {
  for (int x = 0; x < width; ++x) {
    float sum = a[x] + b[x];
    float product = a[x] * b[x];
    out[x] = sum - product;
  }
}
}  // namespace kernels

const NodeSpec& screen_spec() {
  static const NodeSpec spec{
      "Screen",
      "merge",
      "a + b - a * b, channel by channel: lightens without passing 1 for inputs in [0, 1]. "
      "Channels of a that b lacks pass through; a one-channel b screens every channel.",
      NodeKind::pixel,
      merge_inputs("The first image.", "The image screened over it."),
      {OutputSpec{"image", "a + b - a * b, with a's channels."}},
      {},
      [](const NodeSetup&) {
        return std::make_unique<BinaryMergeNode>(kernels::screen_row_simd,
                                                 kernels::screen_row_reference);
      }};
  return spec;
}

}  // namespace inkpass::nodes
#endif
