// Add: out = a + b per channel (Nuke's Merge "plus"): light layers, glows.

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "nodes/add.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep
#include <hwy/highway.h>

HWY_BEFORE_NAMESPACE();
namespace inkpass::nodes::HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

void AddRow(const float* a, const float* b, float* out, int width) {
  const hn::ScalableTag<float> d;
  for (int x = 0; x < width; x += int(hn::Lanes(d)))
    hn::Store(hn::Add(hn::Load(d, a + x), hn::Load(d, b + x)), d, out + x);
}

}  // namespace inkpass::nodes::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
#include "nodes/kernels.h"
#include "nodes/node_support.h"

namespace inkpass::nodes {
HWY_EXPORT(AddRow);

namespace kernels {
void add_row_simd(const float* a, const float* b, float* out, int width) {
  HWY_DYNAMIC_DISPATCH(AddRow)(a, b, out, width);
}
void add_row_reference(const float* a, const float* b, float* out, int width) {
  for (int x = 0; x < width; ++x) out[x] = a[x] + b[x];
}
}  // namespace kernels

const NodeSpec& add_spec() {
  static const NodeSpec spec{
      "Add",
      "merge",
      "a + b, channel by channel. Channels of a that b lacks pass through; a one-channel b "
      "is added to every channel of a.",
      NodeKind::pixel,
      merge_inputs("The first image.", "The image added to it."),
      {OutputSpec{"image", "a + b, with a's channels."}},
      {},
      [](const NodeSetup&) {
        return std::make_unique<BinaryMergeNode>(kernels::add_row_simd, kernels::add_row_reference);
      }};
  return spec;
}

}  // namespace inkpass::nodes
#endif
