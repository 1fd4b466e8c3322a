// Goldens of small graphs (tests/data/comp/*.jsonc) on a tiny checked-in render, run
// through the CLI, so the whole path (parse, compile, fuse, kernels, write) is pinned.

#include <gtest/gtest.h>

#include "golden/golden.h"
#include "support/test_support.h"

namespace inkpass {
namespace {

const std::string kGraphs = std::string(INKPASS_SOURCE_DIR) + "/tests/data/comp/";

// design.md's colour thresholds: SIMD targets may differ in the last bits of Grade's
// exp/log and OCIO's own SIMD paths, never by a visible amount.
const std::vector<std::string> kColour = {"--fail",     "0.004", "--failpercent", "0.02",
                                          "--hardfail", "0.012", "--warn",        "0.002"};

void run_golden(const std::string& graph, const std::string& output,
                const std::vector<std::string>& channels) {
  test::ScratchDir dir;
  const std::string produced = dir.file(output);
  for (const char* threads : {"1", "2"}) {
    auto r = test::run_inkpass(
        {"comp", kGraphs + graph, "--set", "out.path=" + produced, "--threads", threads});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    ASSERT_EQ(r.out, "Saved: '" + produced + "'\nProgress: 1/1 frames (100%)\n");
    test::check_golden(produced, "comp/" + output,
                       {{channels, kColour, "colour: design.md's thresholds"}});
  }
}

TEST(CompGolden, MergeAndFilterNodes) {
  run_golden("merge_filters.jsonc", "merge_filters.exr", {"R", "G", "B", "A"});
}

TEST(CompGolden, ColorSpaceRoundTripToDisplayPng) {
  run_golden("display_png.jsonc", "display.png", {"R", "G", "B", "A"});
}

}  // namespace
}  // namespace inkpass
