#pragma once
// Golden images: run the CLI on tiny inputs and compare with a reference in tests/data/golden
// through `inkpass diff`, with thresholds per channel group. UPDATE_GOLDENS=1 rewrites the
// references instead and appends to an HTML report (build/.../golden-report.html) with a
// preview of each, to look at before committing.

#include <string>
#include <vector>

namespace inkpass::test {

struct ChannelGroup {
  std::vector<std::string> channels;
  std::vector<std::string> thresholds;  // inkpass diff options, e.g. {"--fail", "0.004"}
  std::string why;                      // the comment every raised threshold needs
};

// Compares `produced` with the golden `name` (a file under tests/data/golden) group by group;
// adds a gtest failure with diff's report for each group that fails.
void check_golden(const std::string& produced, const std::string& name,
                  const std::vector<ChannelGroup>& groups);

}  // namespace inkpass::test
