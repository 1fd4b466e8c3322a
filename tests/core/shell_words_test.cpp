// Shell words: what the viewer's comp line and the farm's task scripts quote, and how the
// farm reads --render and --comp.
#include "core/shell_words.h"

#include <gtest/gtest.h>

namespace inkpass {
namespace {

using Words = std::vector<std::string>;

TEST(ShellWords, QuotesOnlyWhatNeedsIt) {
  EXPECT_EQ(shell_quote("ink.width_px=3"), "ink.width_px=3");
  EXPECT_EQ(shell_quote("paper_color=[1, 0.5, 0]"), "'paper_color=[1, 0.5, 0]'");
  EXPECT_EQ(shell_quote("it's"), "'it'\\''s'");
  EXPECT_EQ(shell_quote(""), "''");
  EXPECT_EQ(shell_quote("renders/r.####.exr"), "'renders/r.####.exr'");
}

TEST(ShellWords, SplitsAsShDoes) {
  EXPECT_EQ(split_shell_words("  scene.gltf   -o r.####.exr\t--size 96x96 "),
            (Words{"scene.gltf", "-o", "r.####.exr", "--size", "96x96"}));
  EXPECT_EQ(split_shell_words("--set 'ink.color=[0, 0, 0]' \"my scene.gltf\" a\\ b"),
            (Words{"--set", "ink.color=[0, 0, 0]", "my scene.gltf", "a b"}));
  EXPECT_EQ(split_shell_words("\"a \\\"q\\\" \\$HOME \\n\" '' x''y"),
            (Words{"a \"q\" $HOME \\n", "", "xy"}));
  EXPECT_EQ(split_shell_words("$HOME"), (Words{"$HOME"})) << "no expansion";
  EXPECT_EQ(split_shell_words(""), Words{});
  EXPECT_EQ(split_shell_words("'open"), std::nullopt);
  EXPECT_EQ(split_shell_words("\"open"), std::nullopt);
  EXPECT_EQ(split_shell_words("end\\"), std::nullopt);
}

TEST(ShellWords, AQuotedWordSplitsBackToItself) {
  for (const std::string word :
       {"plain", "two words", "it's", "", "a\"b", "$x `y`", "tab\there", "new\nline", "\\"}) {
    const auto words = split_shell_words("x " + shell_quote(word) + " y");
    ASSERT_TRUE(words) << word;
    EXPECT_EQ(*words, (Words{"x", word, "y"})) << word;
  }
}

}  // namespace
}  // namespace inkpass
