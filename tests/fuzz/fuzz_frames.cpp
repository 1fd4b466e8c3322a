// The frame-spec grammar (oiiotool's: 1-10, 10-1, 1-10x2, 1-10y2, lists) and the path
// patterns (####, @@@, %04d). Input: the spec, a newline, the pattern.

#include <string>

#include "core/diagnostics.h"
#include "io/frames.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace inkpass;
  const std::string_view text = fuzz::as_text(data, size);
  const size_t newline = text.find('\n');
  const std::string_view spec = text.substr(0, newline);
  const std::string_view pattern =
      newline == std::string_view::npos ? std::string_view() : text.substr(newline + 1);
  try {
    const std::vector<int> frames = io::parse_frame_spec(spec);
    if (frames.size() > (size_t(1) << 24)) __builtin_trap();  // the parser's own cap
  } catch (const Failure& f) {
    if (f.exit_code() != ExitCode::usage) __builtin_trap();
  }
  try {
    (void)io::has_frame_token(pattern);
    for (int frame : {0, 1, -7, 1001, 2147483647, -2147483647 - 1})
      (void)io::expand_frame_pattern(pattern, frame);
  } catch (const Failure& f) {
    if (f.exit_code() != ExitCode::usage) __builtin_trap();
  }
  return 0;
}
