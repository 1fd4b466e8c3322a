#include "io/frames.h"

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <limits>

#include "core/diagnostics.h"

namespace inkpass::io {
namespace {

constexpr const char* kSpecHint = "frame specs look like 1-10, 1-10x2, 1,3,5-7";
constexpr const char* kPatternHint =
    "frame tokens are ####, @@@, %d and %04d; write %% for a literal %";

// File name components are capped at 255 bytes on every platform we write to, so a wider
// "%0Nd" is a typo, and refusing it keeps "%0999999999d" from allocating a gigabyte.
constexpr size_t kMaxPadding = 255;

bool is_digit(char c) {
  return c >= '0' && c <= '9';
}

bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f';
}

class SpecParser {
 public:
  explicit SpecParser(std::string_view spec) : spec_(spec) {}

  std::vector<int> parse() {
    if (spec_.empty()) fail(0, "the spec is empty");
    for (size_t i = 0; i < spec_.size(); ++i) {
      if (is_space(spec_[i])) fail(i, "whitespace is not allowed");
    }

    // Every range is counted before any frame is stored, so the cap holds however
    // large a range the spec names.
    std::vector<Range> ranges;
    size_t total = 0;
    for (;;) {
      const size_t item = pos_;
      if (at_end() || at(',')) fail(pos_, "empty item");
      Range range;
      range.first = range.last = number("frame number");
      const char* expected = "'-' or ','";
      if (at('-')) {
        ++pos_;
        range.last = number("frame number");
        expected = "'x', 'y' or ','";
        if (at('x') || at('y')) {
          range.complement = at('y');
          ++pos_;
          const size_t step_at = pos_;
          range.step = number("step");
          if (range.step < 1) {
            fail(step_at, "step must be 1 or more", "a range counts down by itself: 10-1, 10-1x2");
          }
          expected = "','";
        }
      }
      if (!at_end() && !at(','))
        fail(pos_, std::string("expected ") + expected + ", found " + found());

      const int64_t span = std::abs(range.last - range.first);
      range.count = range.complement ? span - span / range.step : span / range.step + 1;
      total += size_t(range.count);
      if (total > kMaxFramesPerSpec) {
        fail(item, "names more than " + std::to_string(kMaxFramesPerSpec) + " frames",
             "split the sequence over several runs");
      }
      ranges.push_back(range);
      if (at_end()) break;
      ++pos_;
    }

    std::vector<int> frames;
    frames.reserve(total);
    for (const Range& r : ranges) {
      const int64_t direction = r.last >= r.first ? 1 : -1;
      for (int64_t k = 0; k < r.count; ++k) {
        // The k-th offset that is not a multiple of the step; only reached with step >= 2,
        // since "y1" selects nothing.
        const int64_t offset = r.complement ? k + k / (r.step - 1) + 1 : k * r.step;
        frames.push_back(int(r.first + direction * offset));
      }
    }
    return frames;
  }

 private:
  // 64-bit so that spans and counts of int-range ends cannot overflow.
  struct Range {
    int64_t first = 0;
    int64_t last = 0;
    int64_t step = 1;
    bool complement = false;
    int64_t count = 0;
  };

  [[noreturn]] void fail(size_t index, const std::string& why, const char* hint = kSpecHint) const {
    fail_usage("frame-spec",
               "bad frame spec '" + std::string(spec_) + "' at character " +
                   std::to_string(index + 1) + ": " + why,
               hint);
  }

  bool at_end() const { return pos_ >= spec_.size(); }
  bool at(char c) const { return !at_end() && spec_[pos_] == c; }

  std::string found() const {
    return at_end() ? "the end of the spec" : "'" + std::string(1, spec_[pos_]) + "'";
  }

  // A signed decimal int; `noun` names it in errors ("frame number", "step").
  int64_t number(const std::string& noun) {
    const size_t start = pos_;
    const bool negative = at('-');
    if (negative) ++pos_;
    if (at_end() || !is_digit(spec_[pos_])) {
      fail(pos_, negative ? "expected a digit after '-', found " + found()
                          : "expected a " + noun + ", found " + found());
    }
    // Saturates just past the int range so that arbitrarily long digit runs are safe.
    constexpr int64_t kLimit = int64_t(std::numeric_limits<int>::max()) + 2;
    int64_t magnitude = 0;
    for (; !at_end() && is_digit(spec_[pos_]); ++pos_) {
      magnitude = std::min(magnitude * 10 + (spec_[pos_] - '0'), kLimit);
    }
    const int64_t value = negative ? -magnitude : magnitude;
    if (value < std::numeric_limits<int>::min() || value > std::numeric_limits<int>::max()) {
      fail(start, noun + " " + std::string(spec_.substr(start, pos_ - start)) + " is out of range");
    }
    return value;
  }

  std::string_view spec_;
  size_t pos_ = 0;
};

// What a '%' starts: "%%", a frame token, or something printf would take but a file
// name pattern must not.
struct PercentToken {
  enum class Kind { literal_percent, frame, malformed } kind;
  size_t length;             // characters the token spans, '%' included
  size_t padding = 0;        // frame: minimum digits
  std::string problem = {};  // malformed: what is wrong
};

PercentToken scan_percent(std::string_view pattern, size_t at) {
  using Kind = PercentToken::Kind;
  size_t i = at + 1;
  if (i < pattern.size() && pattern[i] == '%') return {Kind::literal_percent, 2};
  const bool zero_padded = i < pattern.size() && pattern[i] == '0';
  const size_t digits_at = i;
  while (i < pattern.size() && is_digit(pattern[i])) ++i;
  const std::string_view digits = pattern.substr(digits_at, i - digits_at);
  const bool closed = i < pattern.size() && pattern[i] == 'd';
  const size_t length = i - at + (i < pattern.size() ? 1 : 0);
  const std::string text(pattern.substr(at, length));
  if (!closed) return {Kind::malformed, length, 0, "'" + text + "' is not a frame token"};
  if (!digits.empty() && !zero_padded) {
    return {Kind::malformed, length, 0,
            "'" + text + "' pads with spaces; use '%0" + std::string(digits) + "d'"};
  }
  size_t padding = 0;
  for (char c : digits) {
    padding = padding * 10 + size_t(c - '0');
    if (padding > kMaxPadding) {
      return {Kind::malformed, length, 0,
              "'" + text + "' pads to more digits than a file name can hold"};
    }
  }
  return {Kind::frame, length, padding};
}

// printf's "%0*d": the minus sign counts toward the width.
void append_padded(std::string& out, int frame, size_t width) {
  const std::string digits = std::to_string(std::abs(int64_t(frame)));
  const size_t length = digits.size() + (frame < 0 ? 1 : 0);
  if (frame < 0) out += '-';
  if (width > length) out.append(width - length, '0');
  out += digits;
}

size_t run_length(std::string_view text, size_t at) {
  size_t end = at;
  while (end < text.size() && text[end] == text[at]) ++end;
  return end - at;
}

}  // namespace

std::vector<int> parse_frame_spec(std::string_view spec) {
  return SpecParser(spec).parse();
}

bool has_frame_token(std::string_view pattern) {
  for (size_t i = 0; i < pattern.size();) {
    if (pattern[i] == '#' || pattern[i] == '@') return true;
    if (pattern[i] != '%') {
      ++i;
      continue;
    }
    const PercentToken token = scan_percent(pattern, i);
    if (token.kind == PercentToken::Kind::frame) return true;
    i += token.length;
  }
  return false;
}

std::string expand_frame_pattern(std::string_view pattern, int frame) {
  std::string out;
  out.reserve(pattern.size() + 8);
  for (size_t i = 0; i < pattern.size();) {
    const char c = pattern[i];
    if (c == '#' || c == '@') {
      const size_t run = run_length(pattern, i);
      append_padded(out, frame, c == '#' && run == 1 ? 4 : run);
      i += run;
    } else if (c == '%') {
      const PercentToken token = scan_percent(pattern, i);
      switch (token.kind) {
        case PercentToken::Kind::literal_percent:
          out += '%';
          break;
        case PercentToken::Kind::frame:
          append_padded(out, frame, token.padding);
          break;
        case PercentToken::Kind::malformed:
          fail_usage("frame-pattern",
                     "bad frame pattern '" + std::string(pattern) + "' at character " +
                         std::to_string(i + 1) + ": " + token.problem,
                     kPatternHint);
      }
      i += token.length;
    } else {
      out += c;
      ++i;
    }
  }
  return out;
}

}  // namespace inkpass::io
