#pragma once
// EXR parts read, and ZIP/ZIPS parts written, chunk by chunk through OpenEXR's C core
// (openexr.h), chunks in parallel under TBB. ZIP and ZIPS chunks are inflated or deflated
// by libdeflate (exr_zip.h): OpenEXR 3.1's C++ API inflates with zlib, one chunk at a time
// per thread. Other compressions are decompressed by the C core, which checks each chunk's
// unpacked size against the header's channel types (the C++ API does not: a type flipped
// from half to uint decoded to garbage). Writes of other compressions stay on the C++ API
// (exr_io.cpp). design.md says why here.

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "core/image.h"
#include "core/metadata.h"
#include "io/checked_file.h"
#include "io/image_io.h"

struct _priv_exr_context_t;  // openexr.h's context, kept out of this header

namespace inkpass::io::detail {

// One file opened for chunk reads. Errors are Failures naming `path` (exit 3).
class ExrChunkReader {
 public:
  ExrChunkReader(const std::string& path, const ReadLimits& limits);
  ~ExrChunkReader();
  ExrChunkReader(const ExrChunkReader&) = delete;
  ExrChunkReader& operator=(const ExrChunkReader&) = delete;

  // True when this reader decodes part `part`: a scanline or tiled (not deep) part of a
  // compression OpenEXR 3.1 knows.
  bool decodes(int part) const;

  // Decodes the pixels of part `part` that lie inside the display window, whose top-left
  // corner is (display_x, display_y) in file coordinates and whose size is the image's, into
  // the image's planes: `channels` maps a file channel name to the image channel it fills.
  // File channels not listed are skipped (never converted). A tiled part's level
  // (level_x, level_y) is read the same way, its pixels starting at the data window's corner.
  void read_part(int part, const std::vector<std::pair<std::string, std::string>>& channels,
                 int display_x, int display_y, Image& image, int level_x = 0,
                 int level_y = 0) const;

  // The levels of part `part`: (0, 0) alone, or (m, m) for each MIP level, or every (x, y)
  // of a RIPMAP.
  std::vector<std::pair<int, int>> levels(int part) const;

  // Decodes every chunk of every level of part `part` and keeps no pixel: a damaged chunk
  // anywhere in the part is a Failure, before a reader that trusts chunks (OpenEXR's C++
  // API, under OIIO) sees it.
  void check_every_chunk(int part) const;

 private:
  // A single-part scanline file ends where its last chunk ends. Without this, a data window
  // damaged to fewer rows reads as an image with its bottom rows missing when the chunks
  // are one row each (RLE, none, ZIPS), since every remaining chunk is still whole.
  // Chunks decoded_first..decoded_last were decoded and reach byte decoded_end; only the
  // leaders of the part's other chunks (of `chunks`, `lines` rows each from first_row) are read.
  void check_file_ends_with_its_chunks(int part, int first_row, int lines, int chunks,
                                       int decoded_first, int decoded_last, uint64_t decoded_end,
                                       uint64_t file_size) const;
  std::string path_;
  _priv_exr_context_t* context_ = nullptr;  // OpenEXR's exr_context_t
};

// One channel to write: its data and the type the file stores it as.
struct ExrOutputChannel {
  const Channel* channel;
  PixelType type;
};

// A part of the file to write: its name (empty for a single-part file) and channels.
struct ExrOutputPart {
  std::string name;
  std::vector<ExrOutputChannel> channels;
};

// Writes a scanline EXR of these parts with ZIP or ZIPS compression into `file`: the
// header (every part with the image's metadata, then `options.metadata`), then each part's
// chunks, deflated in parallel and written in order. Calls options.on_progress after every
// kWriteRowsPerBlock rows of a part (rows counted over all parts).
void write_exr_zip(const Image& image, std::vector<ExrOutputPart> parts, CheckedFile& file,
                   const std::string& final_path, const WriteOptions& options);

}  // namespace inkpass::io::detail
