#pragma once
// Command lines as POSIX shell words: quoting a word so a shell reads it back unchanged
// (the viewer's "comp" line, the farm's task scripts), and splitting a line the way a
// shell would (the farm's --render and --comp arguments).

#include <optional>
#include <string>
#include <vector>

namespace inkpass {

// A word for a POSIX shell: as it is when it needs no quoting, else in single quotes.
std::string shell_quote(const std::string& word);

// The words of `line` as sh splits them: blanks separate words; '...' keeps everything,
// "..." keeps everything but \" \\ \$ \` (and no expansion is done: $ is literal), a
// backslash outside quotes keeps the next character. Nullopt for an unclosed quote or a
// trailing backslash.
std::optional<std::vector<std::string>> split_shell_words(const std::string& line);

}  // namespace inkpass
