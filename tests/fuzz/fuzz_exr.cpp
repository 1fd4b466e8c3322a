// The EXR read path through inkpass's caps: header (every part, attribute sizes, windows,
// channels) and pixels (chunk table, decompression; MIP levels; diff --idiff-compat's
// check of every chunk before OIIO opens the file), with limits small enough that a
// valid-looking header cannot make the fuzzer run out of memory.

#include <algorithm>

#include "core/diagnostics.h"
#include "io/image_io.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace inkpass;
  const std::string path = fuzz::input_file("input.exr", data, size);
  io::ReadOptions options;
  options.limits.max_width = options.limits.max_height = 2048;
  options.limits.max_bytes = size_t(256) << 20;
  try {
    const io::ImageHeader header = io::read_header(path, options.limits);
    const Image image = io::read_image(path, options);
    // What the reader promises: the display window's size and the header's channels.
    if (image.width() != header.width || image.height() != header.height ||
        image.channels().size() != header.channels.size())
      __builtin_trap();
    // MIP levels (diff -a): each level the header counts decodes, no larger than the data
    // window (not the display window: an overscan data window is larger).
    for (int level = 1; level < std::min(header.mip_levels, 4); ++level) {
      options.mip_level = level;
      const Image smaller = io::read_image(path, options);
      if (smaller.width() > header.data_window.width() ||
          smaller.height() > header.data_window.height())
        __builtin_trap();
    }
    // diff --idiff-compat's reader: every chunk of every part and level checked first.
    const io::IdiffReader idiff(path, options.limits);
    if (idiff.subimages() < 1) __builtin_trap();
  } catch (const Failure& f) {
    if (f.exit_code() != ExitCode::malformed_input) __builtin_trap();
  }
  return 0;
}
