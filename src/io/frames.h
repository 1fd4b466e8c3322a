#pragma once
// Frame specs and file-name patterns with oiiotool's grammar.
//
// Specs:   "7"  "1-10"  "10-1" (counts down)  "1-10x2" (every 2nd)  "1-10y2" (the frames
//          x2 would skip)  "1,3,5-7"  negative frames "-5--1". Whitespace is not allowed.
// Patterns: a run of '#' is a zero-padded frame number, one digit per '#' ("####" ->
//          0042, as Nuke, Houdini and Blender read it), except that a lone '#' means four
//          digits (oiiotool); a run of '@' is one digit per '@'; "%0Nd" / "%d" as printf.
//          Padding counts a minus sign, as printf does: frame -2 in "####" is "-002".

#include <string>
#include <string_view>
#include <vector>

namespace inkpass::io {

// Most frames one spec may name: a guard against "1-2000000000" exhausting memory.
inline constexpr size_t kMaxFramesPerSpec = 1'000'000;

// The frames in the order the spec names them (duplicates kept, as oiiotool keeps them).
// Throws Failure (ExitCode::usage, code "frame-spec") whose message quotes the spec and
// says at which character it went wrong.
std::vector<int> parse_frame_spec(std::string_view spec);

// True when the pattern holds a frame token ('#', '@' or a printf "%d" form).
bool has_frame_token(std::string_view pattern);

// The file name for one frame: every frame token replaced. A pattern with no token is
// returned unchanged. Throws Failure (usage, "frame-pattern") for a malformed "%" token.
std::string expand_frame_pattern(std::string_view pattern, int frame);

}  // namespace inkpass::io
