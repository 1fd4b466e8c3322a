#include "io/frames.h"

#include <gtest/gtest.h>

#include <climits>
#include <optional>
#include <string>
#include <vector>

#include "core/diagnostics.h"

namespace inkpass::io {
namespace {

using Frames = std::vector<int>;

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// The Failure that parse_frame_spec throws for `spec`; nullopt (and a test failure) when
// it throws none.
std::optional<Failure> spec_failure(const std::string& spec) {
  try {
    const Frames frames = parse_frame_spec(spec);
    ADD_FAILURE() << "'" << spec << "' parsed to " << frames.size() << " frames";
  } catch (const Failure& failure) {
    return failure;
  }
  return std::nullopt;
}

std::optional<Failure> pattern_failure(const std::string& pattern) {
  try {
    ADD_FAILURE() << "'" << pattern << "' expanded to '" << expand_frame_pattern(pattern, 1) << "'";
  } catch (const Failure& failure) {
    return failure;
  }
  return std::nullopt;
}

TEST(FrameSpec, SingleFrame) {
  EXPECT_EQ(parse_frame_spec("7"), Frames({7}));
  EXPECT_EQ(parse_frame_spec("0"), Frames({0}));
  EXPECT_EQ(parse_frame_spec("-3"), Frames({-3}));
  EXPECT_EQ(parse_frame_spec("007"), Frames({7}));
}

TEST(FrameSpec, Range) {
  EXPECT_EQ(parse_frame_spec("1-5"), Frames({1, 2, 3, 4, 5}));
  EXPECT_EQ(parse_frame_spec("4-4"), Frames({4}));
}

TEST(FrameSpec, RangeCountsDown) {
  EXPECT_EQ(parse_frame_spec("10-1"), Frames({10, 9, 8, 7, 6, 5, 4, 3, 2, 1}));
  EXPECT_EQ(parse_frame_spec("2--2"), Frames({2, 1, 0, -1, -2}));
}

TEST(FrameSpec, NegativeRanges) {
  EXPECT_EQ(parse_frame_spec("-5--1"), Frames({-5, -4, -3, -2, -1}));
  EXPECT_EQ(parse_frame_spec("-3-2"), Frames({-3, -2, -1, 0, 1, 2}));
  EXPECT_EQ(parse_frame_spec("-1--3"), Frames({-1, -2, -3}));
}

TEST(FrameSpec, XStep) {
  EXPECT_EQ(parse_frame_spec("1-10x3"), Frames({1, 4, 7, 10}));
  EXPECT_EQ(parse_frame_spec("1-10x2"), Frames({1, 3, 5, 7, 9}));
  EXPECT_EQ(parse_frame_spec("1-10x1"), parse_frame_spec("1-10"));
  EXPECT_EQ(parse_frame_spec("1-10x20"), Frames({1}));
  EXPECT_EQ(parse_frame_spec("-6--1x2"), Frames({-6, -4, -2}));
}

TEST(FrameSpec, XStepCountsDown) {
  EXPECT_EQ(parse_frame_spec("10-1x3"), Frames({10, 7, 4, 1}));
  EXPECT_EQ(parse_frame_spec("10-1x4"), Frames({10, 6, 2}));
}

TEST(FrameSpec, YStepIsTheComplementOfX) {
  EXPECT_EQ(parse_frame_spec("1-10y3"), Frames({2, 3, 5, 6, 8, 9}));
  EXPECT_EQ(parse_frame_spec("1-10y2"), Frames({2, 4, 6, 8, 10}));
  EXPECT_EQ(parse_frame_spec("10-1y3"), Frames({9, 8, 6, 5, 3, 2}));
  EXPECT_EQ(parse_frame_spec("-3-3y3"), Frames({-2, -1, 1, 2}));
  EXPECT_EQ(parse_frame_spec("1-10y20"), Frames({2, 3, 4, 5, 6, 7, 8, 9, 10}));
}

// As in oiiotool: x1 takes every frame, so y1 takes none; that is not an error.
TEST(FrameSpec, YStepOneSelectsNothing) {
  EXPECT_EQ(parse_frame_spec("1-10y1"), Frames());
  EXPECT_EQ(parse_frame_spec("5,1-2000000000y1,6"), Frames({5, 6}));
}

TEST(FrameSpec, ListKeepsOrderAndDuplicates) {
  EXPECT_EQ(parse_frame_spec("1,3,5-7"), Frames({1, 3, 5, 6, 7}));
  EXPECT_EQ(parse_frame_spec("5,1,5,1-2,2"), Frames({5, 1, 5, 1, 2, 2}));
  EXPECT_EQ(parse_frame_spec("3-1,1-3x2,-1"), Frames({3, 2, 1, 1, 3, -1}));
}

TEST(FrameSpec, IntLimits) {
  EXPECT_EQ(parse_frame_spec("2147483647"), Frames({INT_MAX}));
  EXPECT_EQ(parse_frame_spec("-2147483648"), Frames({INT_MIN}));
  EXPECT_EQ(parse_frame_spec("2147483645-2147483647"), Frames({INT_MAX - 2, INT_MAX - 1, INT_MAX}));
  EXPECT_EQ(parse_frame_spec("-2147483647--2147483648"), Frames({INT_MIN + 1, INT_MIN}));
  EXPECT_EQ(parse_frame_spec("0-2147483647x2147483647"), Frames({0, INT_MAX}));
}

TEST(FrameSpec, BadSpecsNameTheCharacter) {
  const struct {
    const char* spec;
    int character;
  } cases[] = {
      {"", 1},
      {",", 1},
      {"1,,2", 3},
      {"1,", 3},
      {",1", 1},
      {"1-", 3},
      {"a", 1},
      {"1-10x", 6},
      {"1-10y", 6},
      {"1--", 4},
      {"--1", 2},
      {"1-10z2", 5},
      {"1.5", 2},
      {"1x2", 2},
      {"1-10x2y3", 7},
      {"1-10x0", 6},
      {"1-10y0", 6},
      {"1-10x-2", 6},
      {"+1", 1},
      {" 1", 1},
      {"1 - 10", 2},
      {"1,\t2", 3},
      {"1-10\n", 5},
      {"99999999999", 1},
      {"1-99999999999", 3},
      {"2147483648", 1},
      {"-2147483649", 1},
      {"1-10x99999999999", 6},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.spec);
    const std::optional<Failure> failure = spec_failure(c.spec);
    ASSERT_TRUE(failure.has_value());
    EXPECT_EQ(failure->diagnostic().code, "frame-spec");
    EXPECT_EQ(failure->exit_code(), ExitCode::usage);
    EXPECT_FALSE(failure->diagnostic().hint.empty());
    const std::string where =
        "bad frame spec '" + std::string(c.spec) + "' at character " + std::to_string(c.character);
    EXPECT_TRUE(contains(failure->diagnostic().message, where)) << failure->diagnostic().message;
    // Printed, control characters are escapes (a tab in the spec shows as \u0009).
    std::string printed = where;
    for (const auto& [raw, escaped] : {std::pair("\t", "\\u0009"), std::pair("\n", "\\u000a")})
      for (size_t at; (at = printed.find(raw)) != std::string::npos;)
        printed.replace(at, 1, escaped);
    EXPECT_TRUE(contains(failure->what(), "error[frame-spec]: " + printed)) << failure->what();
  }
}

TEST(FrameSpec, ExactMessages) {
  const struct {
    const char* spec;
    const char* message;
  } cases[] = {
      {"1-10x0", "bad frame spec '1-10x0' at character 6: step must be 1 or more"},
      {"1-10x-3", "bad frame spec '1-10x-3' at character 6: step must be 1 or more"},
      {"", "bad frame spec '' at character 1: the spec is empty"},
      {"1,,2", "bad frame spec '1,,2' at character 3: empty item"},
      {"1,", "bad frame spec '1,' at character 3: empty item"},
      {"a", "bad frame spec 'a' at character 1: expected a frame number, found 'a'"},
      {"1-",
       "bad frame spec '1-' at character 3: expected a frame number, found the end of the spec"},
      {"1--",
       "bad frame spec '1--' at character 4: expected a digit after '-', found the end of "
       "the spec"},
      {"1-10x",
       "bad frame spec '1-10x' at character 6: expected a step, found the end of the spec"},
      {"1-10z2", "bad frame spec '1-10z2' at character 5: expected 'x', 'y' or ',', found 'z'"},
      {"1.5", "bad frame spec '1.5' at character 2: expected '-' or ',', found '.'"},
      {"1-9x2y", "bad frame spec '1-9x2y' at character 6: expected ',', found 'y'"},
      {"1 ", "bad frame spec '1 ' at character 2: whitespace is not allowed"},
      {"1-99999999999",
       "bad frame spec '1-99999999999' at character 3: frame number 99999999999 is out of range"},
      {"-99999999999",
       "bad frame spec '-99999999999' at character 1: frame number -99999999999 "
       "is out of range"},
      {"1-9x4294967296",
       "bad frame spec '1-9x4294967296' at character 5: step 4294967296 is out of range"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.spec);
    const std::optional<Failure> failure = spec_failure(c.spec);
    ASSERT_TRUE(failure.has_value());
    EXPECT_EQ(failure->diagnostic().message, c.message);
  }
}

TEST(FrameSpec, HintsSayHowToWriteIt) {
  const std::optional<Failure> garbage = spec_failure("1-");
  ASSERT_TRUE(garbage.has_value());
  EXPECT_EQ(garbage->diagnostic().hint, "frame specs look like 1-10, 1-10x2, 1,3,5-7");
  EXPECT_EQ(std::string(garbage->what()),
            "error[frame-spec]: bad frame spec '1-' at character 3: expected a frame number, "
            "found the end of the spec\n  hint: frame specs look like 1-10, 1-10x2, 1,3,5-7");

  const std::optional<Failure> step = spec_failure("10-1x-2");
  ASSERT_TRUE(step.has_value());
  EXPECT_TRUE(contains(step->diagnostic().hint, "10-1")) << step->diagnostic().hint;
}

TEST(FrameSpec, CapAllowsExactlyTheMaximum) {
  ASSERT_EQ(kMaxFramesPerSpec, 1'000'000u);
  const Frames frames = parse_frame_spec("1-1000000");
  ASSERT_EQ(frames.size(), kMaxFramesPerSpec);
  EXPECT_EQ(frames.front(), 1);
  EXPECT_EQ(frames[499'999], 500'000);
  EXPECT_EQ(frames.back(), 1'000'000);
  EXPECT_EQ(parse_frame_spec("1-500000,1-500000").size(), kMaxFramesPerSpec);
  EXPECT_EQ(parse_frame_spec("1-2000000x2").size(), kMaxFramesPerSpec);
}

TEST(FrameSpec, CapRejectsMore) {
  const struct {
    const char* spec;
    int character;  // the item that goes over
  } cases[] = {
      {"1-1000001", 1},
      {"1-2000000", 1},
      {"1-500000,1-500001", 10},
      {"7,1-1000000", 3},
      {"1-2000001x2", 1},
      {"1-1500003y3", 1},
      // Counted, not enumerated: these must fail at once rather than exhaust memory.
      {"1-2000000000", 1},
      {"-2147483648-2147483647", 1},
      {"2147483647--2147483648y2", 1},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.spec);
    const std::optional<Failure> failure = spec_failure(c.spec);
    ASSERT_TRUE(failure.has_value());
    EXPECT_EQ(failure->diagnostic().code, "frame-spec");
    EXPECT_EQ(failure->exit_code(), ExitCode::usage);
    EXPECT_EQ(failure->diagnostic().message, "bad frame spec '" + std::string(c.spec) +
                                                 "' at character " + std::to_string(c.character) +
                                                 ": names more than 1000000 frames");
  }
}

TEST(FramePattern, HashRunIsOneDigitPerHash) {
  EXPECT_EQ(expand_frame_pattern("shot.####.exr", 7), "shot.0007.exr");
  EXPECT_EQ(expand_frame_pattern("shot.##.exr", 7), "shot.07.exr");
  EXPECT_EQ(expand_frame_pattern("shot.######.exr", 42), "shot.000042.exr");
}

TEST(FramePattern, LoneHashIsFourDigits) {
  EXPECT_EQ(expand_frame_pattern("shot.#.exr", 7), "shot.0007.exr");
  EXPECT_EQ(expand_frame_pattern("#", 123), "0123");
}

TEST(FramePattern, AtRunIsOneDigitPerAt) {
  EXPECT_EQ(expand_frame_pattern("shot.@@@.exr", 7), "shot.007.exr");
  EXPECT_EQ(expand_frame_pattern("shot.@.exr", 7), "shot.7.exr");
}

TEST(FramePattern, PrintfTokens) {
  EXPECT_EQ(expand_frame_pattern("shot.%04d.exr", 7), "shot.0007.exr");
  EXPECT_EQ(expand_frame_pattern("shot.%d.exr", 7), "shot.7.exr");
  EXPECT_EQ(expand_frame_pattern("shot.%02d.exr", 7), "shot.07.exr");
  EXPECT_EQ(expand_frame_pattern("shot.%010d.exr", 7), "shot.0000000007.exr");
  EXPECT_EQ(expand_frame_pattern("shot.%0d.exr", 7), "shot.7.exr");
}

TEST(FramePattern, EveryTokenIsReplaced) {
  EXPECT_EQ(expand_frame_pattern("f####/s.####.exr", 12), "f0012/s.0012.exr");
  EXPECT_EQ(expand_frame_pattern("a#_b@@_c%03d_d%d", 5), "a0005_b05_c005_d5");
}

TEST(FramePattern, NegativeFramesCountTheSign) {
  EXPECT_EQ(expand_frame_pattern("####", -2), "-002");
  EXPECT_EQ(expand_frame_pattern("#", -2), "-002");
  EXPECT_EQ(expand_frame_pattern("%04d", -2), "-002");
  EXPECT_EQ(expand_frame_pattern("@@", -2), "-2");
  EXPECT_EQ(expand_frame_pattern("%d", -2), "-2");
  EXPECT_EQ(expand_frame_pattern("####", -1234), "-1234");
  EXPECT_EQ(expand_frame_pattern("%012d", INT_MIN), "-02147483648");
}

TEST(FramePattern, WideFramesAreNotTruncated) {
  EXPECT_EQ(expand_frame_pattern("shot.####.exr", 12345), "shot.12345.exr");
  EXPECT_EQ(expand_frame_pattern("@", 2147483647), "2147483647");
  EXPECT_EQ(expand_frame_pattern("%02d", 100), "100");
}

TEST(FramePattern, DoublePercentIsALiteralPercent) {
  EXPECT_EQ(expand_frame_pattern("mix_50%%.####.exr", 3), "mix_50%.0003.exr");
  EXPECT_EQ(expand_frame_pattern("%%d.%d", 3), "%d.3");
  EXPECT_EQ(expand_frame_pattern("%%%04d", 3), "%0003");
}

TEST(FramePattern, NoTokenIsUnchanged) {
  EXPECT_EQ(expand_frame_pattern("beauty.exr", 7), "beauty.exr");
  EXPECT_EQ(expand_frame_pattern("", 7), "");
}

TEST(FramePattern, MalformedPercentTokens) {
  const struct {
    const char* pattern;
    int character;
  } cases[] = {
      {"shot.%s.exr", 6}, {"%", 1},     {"shot.%", 6}, {"a%05", 2},
      {"%5d", 1},         {"%-4d", 1},  {"%x", 1},     {"####.%ld", 6},
      {"%%%", 3},         {"%04d%", 5}, {"%0300d", 1}, {"50%.exr", 3},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.pattern);
    const std::optional<Failure> failure = pattern_failure(c.pattern);
    ASSERT_TRUE(failure.has_value());
    EXPECT_EQ(failure->diagnostic().code, "frame-pattern");
    EXPECT_EQ(failure->exit_code(), ExitCode::usage);
    EXPECT_FALSE(failure->diagnostic().hint.empty());
    const std::string where = "bad frame pattern '" + std::string(c.pattern) + "' at character " +
                              std::to_string(c.character) + ": ";
    EXPECT_TRUE(contains(failure->diagnostic().message, where)) << failure->diagnostic().message;
    EXPECT_TRUE(contains(failure->what(), "error[frame-pattern]: " + where)) << failure->what();
  }
}

TEST(FramePattern, MalformedPercentMessages) {
  const struct {
    const char* pattern;
    const char* message;
  } cases[] = {
      {"shot.%s.exr", "bad frame pattern 'shot.%s.exr' at character 6: '%s' is not a frame token"},
      {"a%05", "bad frame pattern 'a%05' at character 2: '%05' is not a frame token"},
      {"a%", "bad frame pattern 'a%' at character 2: '%' is not a frame token"},
      {"s.%5d.exr",
       "bad frame pattern 's.%5d.exr' at character 3: '%5d' pads with spaces; use "
       "'%05d'"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.pattern);
    const std::optional<Failure> failure = pattern_failure(c.pattern);
    ASSERT_TRUE(failure.has_value());
    EXPECT_EQ(failure->diagnostic().message, c.message);
  }
}

TEST(FramePattern, HasFrameToken) {
  EXPECT_TRUE(has_frame_token("shot.####.exr"));
  EXPECT_TRUE(has_frame_token("shot.#.exr"));
  EXPECT_TRUE(has_frame_token("shot.@@@.exr"));
  EXPECT_TRUE(has_frame_token("shot.@.exr"));
  EXPECT_TRUE(has_frame_token("shot.%04d.exr"));
  EXPECT_TRUE(has_frame_token("shot.%d.exr"));
  EXPECT_TRUE(has_frame_token("50%%.%d.exr"));
  EXPECT_TRUE(has_frame_token("%s.####"));

  EXPECT_FALSE(has_frame_token(""));
  EXPECT_FALSE(has_frame_token("beauty.exr"));
  EXPECT_FALSE(has_frame_token("50%%d.exr"));
  EXPECT_FALSE(has_frame_token("shot.%s.exr"));
  EXPECT_FALSE(has_frame_token("shot.%5d.exr"));
  EXPECT_FALSE(has_frame_token("shot.%04"));
  EXPECT_FALSE(has_frame_token("100%"));
}

}  // namespace
}  // namespace inkpass::io
