#include "nodes/node_support.h"

#include <cstring>

#include "core/simd.h"

namespace inkpass::nodes {

std::vector<int> match_channels(const ImageFormat& a, const ImageFormat& b) {
  std::vector<int> matched(a.channels.size(), -1);
  for (size_t c = 0; c < a.channels.size(); ++c)
    matched[c] = b.channels.size() == 1 ? 0 : b.channel_index(a.channels[c]);
  return matched;
}

int coverage_channel(const ImageFormat& alpha, InferResult& result) {
  int channel = alpha.channel_index("A");
  if (channel < 0 && alpha.channels.size() == 1) channel = 0;
  if (channel >= 0) return channel;
  result.problems.push_back(NodeProblem{"input-channels",
                                        "input 'alpha' has channels " +
                                            graph::describe_channels(alpha.channels) +
                                            ": it needs an A channel, or one channel",
                                        {},
                                        "alpha",
                                        "link the beauty (aovs.beauty), whose A is the coverage"});
  return 0;
}

InferResult BinaryMergeNode::infer(const InferArgs& args) {
  InferResult result;
  const ImageFormat& a = *args.inputs[0];
  const ImageFormat& b = *args.inputs[1];
  b_channel_ = match_channels(a, b);
  bool any = false;
  for (int c : b_channel_) any = any || c >= 0;
  if (!any)
    result.problems.push_back(NodeProblem{"channel-mismatch",
                                          "inputs 'a' (" + graph::describe_channels(a.channels) +
                                              ") and 'b' (" + graph::describe_channels(b.channels) +
                                              ") share no channel, so the merge would do nothing",
                                          {},
                                          "b",
                                          "Shuffle one of them to matching names"});
  result.outputs.push_back(a);
  return result;
}

void BinaryMergeNode::process_row(const RowArgs& args) const {
  BinaryRow row = simd_enabled() ? simd_ : reference_;
  for (size_t c = 0; c < b_channel_.size(); ++c) {
    const float* a = args.inputs[0][c];
    if (b_channel_[c] < 0) {
      std::memcpy(args.outputs[c], a, sizeof(float) * size_t(args.width));
    } else {
      row(a, args.inputs[1][b_channel_[c]], args.outputs[c], args.width);
    }
  }
}

std::vector<InputSpec> merge_inputs(const std::string& a_doc, const std::string& b_doc) {
  return {InputSpec{"a", a_doc, false, 0, {}}, InputSpec{"b", b_doc, false, 0, {}}};
}

}  // namespace inkpass::nodes
