// Goldens of the sample graphs (samples/graphs/*.jsonc, the look the README shows) on a
// checked-in 128x96 render of the still life, run through the CLI with their input and
// output paths overridden.

#include <gtest/gtest.h>

#include "golden/golden.h"
#include "support/test_support.h"

namespace inkpass {
namespace {

const std::string kSource = INKPASS_SOURCE_DIR;

class SampleGraph : public ::testing::TestWithParam<std::string> {};

TEST_P(SampleGraph, MatchesItsGolden) {
  test::ScratchDir dir;
  const std::string name = GetParam();
  const std::string produced = dir.file(name + ".png");
  auto r = test::run_inkpass({"comp", kSource + "/samples/graphs/" + name + ".jsonc", "--set",
                              "aovs.path=" + kSource + "/tests/data/comp/still_life_128x96.exr",
                              "--set", "out.path=" + produced});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // design.md's colour thresholds; 8-bit PNGs of banded colour sit on rounding edges (a band
  // at 0.5 is 127.5/255), so SIMD targets may differ there by one level.
  test::check_golden(
      produced, "samples/" + name + ".png",
      {{{"R", "G", "B"},
        {"--fail", "0.004", "--failpercent", "0.02", "--hardfail", "0.012", "--warn", "0.002"},
        "colour: design.md's thresholds"}});
}

INSTANTIATE_TEST_SUITE_P(All, SampleGraph,
                         ::testing::Values("toon", "cel_only", "hatch_only", "outline_only",
                                           "ink_over"));

}  // namespace
}  // namespace inkpass
