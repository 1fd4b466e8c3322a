// Multiply: out = a * b per channel (Nuke's Merge "multiply"); the paper's eq. 16,
// C_out = C_TAM * C_cel, is this node (method.md §3).

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "nodes/multiply.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep
#include <hwy/highway.h>

HWY_BEFORE_NAMESPACE();
namespace inkpass::nodes::HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

void MultiplyRow(const float* a, const float* b, float* out, int width) {
  const hn::ScalableTag<float> d;
  for (int x = 0; x < width; x += int(hn::Lanes(d)))
    hn::Store(hn::Mul(hn::Load(d, a + x), hn::Load(d, b + x)), d, out + x);
}

}  // namespace inkpass::nodes::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
#include "nodes/kernels.h"
#include "nodes/node_support.h"

namespace inkpass::nodes {
HWY_EXPORT(MultiplyRow);

namespace kernels {
void multiply_row_simd(const float* a, const float* b, float* out, int width) {
  HWY_DYNAMIC_DISPATCH(MultiplyRow)(a, b, out, width);
}
void multiply_row_reference(const float* a, const float* b, float* out, int width) {
  for (int x = 0; x < width; ++x) out[x] = a[x] * b[x];
}
}  // namespace kernels

const NodeSpec& multiply_spec() {
  static const NodeSpec spec{
      "Multiply",
      "merge",
      "a * b, channel by channel. Channels of a that b lacks pass through; a one-channel b "
      "(a mask, hatching) multiplies every channel of a.",
      NodeKind::pixel,
      merge_inputs("The image to multiply.", "What to multiply it by."),
      {OutputSpec{"image", "a * b, with a's channels."}},
      {},
      [](const NodeSetup&) {
        return std::make_unique<BinaryMergeNode>(kernels::multiply_row_simd,
                                                 kernels::multiply_row_reference);
      }};
  return spec;
}

}  // namespace inkpass::nodes
#endif
