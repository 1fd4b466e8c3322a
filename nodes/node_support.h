#pragma once
// Shared pieces of node files: spec-building shorthands and the channel matching that every
// two-input merge uses (Nuke's rule: the output has A's channels... here `a`'s; a channel
// that `b` lacks passes through from `a` unchanged, and a one-channel `b` (a mask, a
// constant) applies to every channel).

#include <string>
#include <vector>

#include "graph/node.h"

namespace inkpass::nodes {

using graph::ImageFormat;
using graph::InferArgs;
using graph::InferResult;
using graph::InputSpec;
using graph::Json;
using graph::Node;
using graph::NodeKind;
using graph::NodeProblem;
using graph::NodeSetup;
using graph::NodeSpec;
using graph::OutputSpec;
using graph::Params;
using graph::ParamSpec;
using graph::ParamType;
using graph::RowArgs;
using graph::RunArgs;

// For each channel of `a`, the channel of `b` it combines with, or -1 (pass through).
std::vector<int> match_channels(const ImageFormat& a, const ImageFormat& b);

// A row function of one channel: out[x] = f(a[x], b[x]) for x < width (rounded up to 16).
using BinaryRow = void (*)(const float* a, const float* b, float* out, int width);

// Merge of two inputs `a` and `b`, channel by channel, with a SIMD row function and its
// scalar reference; which one runs follows the SIMD policy (core/simd.h).
class BinaryMergeNode : public graph::PixelNode {
 public:
  BinaryMergeNode(BinaryRow simd, BinaryRow reference) : simd_(simd), reference_(reference) {}
  InferResult infer(const InferArgs& args) override;
  void process_row(const RowArgs& args) const override;

 private:
  BinaryRow simd_;
  BinaryRow reference_;
  std::vector<int> b_channel_;
};

// The channel of a coverage input (CelShade's and Hatch's `alpha`): an image's A (aovs.beauty),
// or the one channel of a mask; otherwise 0, with an input-channels problem in `result`.
int coverage_channel(const ImageFormat& alpha, InferResult& result);

// The two standard inputs of a merge.
std::vector<InputSpec> merge_inputs(const std::string& a_doc, const std::string& b_doc);

// Rounds a row width up to whole 16-float vectors (rows are padded that far).
inline int padded_width(int width) {
  return (width + 15) & ~15;
}

}  // namespace inkpass::nodes
