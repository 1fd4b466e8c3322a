#pragma once
// Running a graph written in a test through the library (load, compile frame 1, execute),
// with its relative paths inside a scratch folder.

#include <string>

#include "support/test_support.h"

namespace inkpass::test {

// Writes `image` as a float32 EXR at dir/name.
void write_float_exr(const Image& image, const ScratchDir& dir, const std::string& name);

// Loads `text` as dir/g.jsonc, compiles frame 1 and executes it; adds a gtest failure with
// the first diagnostic when loading or compiling fails.
void run_graph(const std::string& text, const ScratchDir& dir);

}  // namespace inkpass::test
