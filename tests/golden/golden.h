#pragma once
// Golden images: run the CLI on tiny inputs and compare with a reference in tests/data/golden:
// EXRs through `inkpass diff` with thresholds per channel group, PNGs in 8-bit code values,
// every channel. A test never writes a reference: a failing or new case leaves its output
// under the build's golden-candidates/ folder, and scripts/update-goldens.sh (which refuses
// to run under CI) prints what changed and by how much, then blesses the candidates.

#include <string>
#include <vector>

namespace inkpass::test {

struct ChannelGroup {
  std::vector<std::string> channels;
  std::vector<std::string> thresholds;  // inkpass diff options, e.g. {"--fail", "0.004"}
  std::string why;                      // the comment every raised threshold needs
};

// Compares `produced` with the golden `name` (a file under tests/data/golden): an EXR group by
// group (a gtest failure with diff's report for each group that fails), a PNG in code values
// (`groups` unused: every channel, alpha included).
void check_golden(const std::string& produced, const std::string& name,
                  const std::vector<ChannelGroup>& groups);

}  // namespace inkpass::test
