#pragma once
// ZIP and ZIPS EXR parts read and written chunk by chunk through OpenEXR's C core
// (openexr.h), every chunk inflated or deflated by libdeflate (exr_zip.h), chunks in
// parallel under TBB. OpenEXR 3.1's C++ API inflates with zlib, one chunk at a time per
// thread; other compressions stay on that path (exr_io.cpp). design.md says why here.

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

  // True when part `part` is ZIP or ZIPS compressed (the parts this reader decodes).
  bool decodes(int part) const;

  // Decodes the pixels of part `part` that lie inside the display window, whose top-left
  // corner is (display_x, display_y) in file coordinates and whose size is the image's, into
  // the image's planes: `channels` maps a file channel name to the image channel it fills.
  // File channels not listed are skipped (never converted).
  void read_part(int part, const std::vector<std::pair<std::string, std::string>>& channels,
                 int display_x, int display_y, Image& image) const;

 private:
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
