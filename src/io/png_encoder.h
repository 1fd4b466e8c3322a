#pragma once
// A PNG encoder whose row filtering and deflate run in parallel strips (issue 13): libpng's
// deflate is serial and was most of a 1080p PNG write. Each strip of rows is filtered
// (libpng's adaptive choice: the filter with the least sum of absolute byte values) and
// deflated on its own with zlib, ended by a sync flush on a byte boundary; the strips are
// stitched into one zlib stream whose Adler-32 is combined from theirs (adler32_combine),
// as pigz does (Mark Adler). Each strip's bytes are one IDAT chunk.

#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "io/checked_file.h"

namespace inkpass::io::detail {

struct PngLayout {
  int width = 0;
  int height = 0;
  int channels = 3;  // 1 grey, 2 grey + alpha, 3 RGB, 4 RGBA
  int bits = 8;      // 8 or 16
  bool srgb = true;  // gAMA, sRGB and cHRM chunks, as libpng writes them for sRGB
  std::vector<std::pair<std::string, std::string>> text;  // tEXt chunks (keyword, value)
  int zlib_level = 3;
};

// Fills rows [y0, y1) with interleaved samples, uint8 or native-endian uint16, rows packed
// (width * channels samples each). Called from several threads at once. Every row is asked
// for once with `again` false; the row above each strip is asked for a second time, with
// `again` true (the filters need it), so a source that counts something counts it once.
using PngRowSource = std::function<void(int y0, int y1, void* rows, bool again)>;

// Writes the whole file into `file` (errors name `final_path`); calls on_progress (rows done, rows
// in all) after each strip is written, and lets an exception from it through.
void encode_png(const PngLayout& layout, const PngRowSource& source, CheckedFile& file,
                const std::string& final_path,
                const std::function<void(int rows_done, int rows_total)>& on_progress);

}  // namespace inkpass::io::detail
