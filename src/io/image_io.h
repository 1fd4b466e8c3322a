#pragma once
// Reading and writing image files. The only code that includes OpenEXR and OIIO.
//
// EXR goes through OpenEXR's own FrameBuffer API straight into planar float slices
// (design.md measured it 2-3x faster than OIIO's read_image), ZIP and ZIPS parts through
// OpenEXR's C core with libdeflate (exr_chunks.h); PNG, JPEG and TIFF are read through OIIO,
// and written through it too, but PNG, which has its own parallel encoder (png_encoder.h).
// Every read caps sizes before decoding and turns every decoder error into a Failure
// (ExitCode::malformed_input) naming the file. Every write is atomic.

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/image.h"
#include "core/metadata.h"

namespace inkpass::io {

enum class PixelType { half, float32, uint32 };
const char* to_string(PixelType type);

enum class Compression { none, zip, zips, piz, dwaa, rle };
const char* to_string(Compression compression);
// "zip", "none", "piz", "dwaa", ...; throws Failure(usage) listing the choices otherwise.
Compression parse_compression(const std::string& name);

struct ChannelInfo {
  std::string name;
  PixelType type = PixelType::half;
  bool operator==(const ChannelInfo&) const = default;
};

// What a file holds, from its header alone (no pixels decoded).
struct ImageHeader {
  std::string path;
  std::string format;  // "openexr", "png", "jpeg", "tiff"
  int width = 0;       // of the display window: the size inkpass images have
  int height = 0;
  Region data_window;  // relative to the display window's origin
  std::vector<ChannelInfo> channels;
  bool tiled = false;
  // MIP levels of the first part (1: none). A RIPMAP EXR counts 1: its levels are not
  // images of one size.
  int mip_levels = 1;
  std::string compression;  // EXR compression name, empty for other formats
  Metadata metadata;
};

// Untrusted-input limits, checked against the header before any pixel is decoded.
struct ReadLimits {
  int max_width = 32768;
  int max_height = 32768;
  int max_tile_size = 8192;
  int max_channels = 1024;
  size_t max_bytes = size_t(8) << 30;  // decoded float32 bytes of the channels read
};

struct ReadOptions {
  // Channels to decode, by full name; empty = all. A name the file lacks is an error.
  std::vector<std::string> channels;
  ReadLimits limits;
  // Colour files (PNG/JPEG/TIFF) are linearised from this OCIO colour space (empty: the
  // file's own "oiio:ColorSpace", else sRGB for 8/16-bit); ignored for EXR, always linear.
  std::string input_colorspace;
  // PNG/JPEG/TIFF: the values as the file stores them, scaled to [0, 1] (code value / the
  // largest code), neither linearised nor premultiplied: what a viewer shows, for comparing
  // display images (inkpass golden). Ignored for EXR.
  bool stored_values = false;
  // EXR: decode through OpenEXR's C++ API (its zlib for ZIP) instead of the C core and
  // libdeflate (exr_chunks.h). The same pixels for a sound file, for benchmarks and the
  // tests that prove it; but that path does not check a chunk's unpacked size, so a damaged
  // channel type decodes to garbage there instead of failing.
  bool exr_through_openexr_cpp = false;
  // The MIP level to decode (0: the full-size image). Level m of an EXR is its data
  // window's corner and the level's size, as OIIO reads it; every part decoded must have the
  // level. A level the file lacks is an error (exr-mip-level, image-mip-level).
  int mip_level = 0;
  // Also TGA (by name and a plausible header: the format has no magic number) and BMP (by
  // magic number), through OIIO: the formats scene files name for their textures.
  bool texture_formats = false;
};

// Applies the process thread limit (core's thread_count()) to the codecs: OpenEXR's decode
// pool gets that many threads; OIIO runs single-threaded inside inkpass's TBB tasks.
void configure_codec_threads();

ImageHeader read_header(const std::string& path, const ReadLimits& limits = {});

// read_header(path) with the default limits, kept in memory while the file is the one that
// was read: the same device, inode, size, modification and change times. A compile reads
// its Read nodes' headers, and the viewer compiles on every edit: a multi-part AOV file's
// header is hundreds of small reads (6 ms for the renderer's 1080p file, performance.md).
// A file changed less than `settle_seconds` ago is read again every time, since an in-place
// rewrite of the same size within the file system's timestamp tick would keep all five.
// The last `capacity` files are kept; a header that fails to read is never kept.
class HeaderCache {
 public:
  explicit HeaderCache(int settle_seconds = 3, size_t capacity = 64);
  ~HeaderCache();
  ImageHeader get(const std::string& path);

 private:
  struct State;
  std::unique_ptr<State> state_;
};

// The process's HeaderCache (the Read node's).
ImageHeader read_header_kept(const std::string& path);

// Decodes a whole image into planar float. The display window becomes the image; pixels
// outside the data window are 0, data outside the display window is cropped. The header
// attributes become the image's metadata.
Image read_image(const std::string& path, const ReadOptions& options = {});

// A file as OIIO 2.4's idiff sees it, for `inkpass diff --idiff-compat`: its subimages
// (an EXR's parts) and their MIP levels as OIIO counts them, each read with the channels in
// OIIO's order and the values as stored (8-bit codes times 1/255; a PNG's colour
// premultiplied by its alpha in integers, as OIIO's reader does), never colour-converted;
// only the data window, at its place in display coordinates.
struct StoredImage {
  Image pixels;  // the data window's size
  int x = 0, y = 0;
};
class IdiffReader {
 public:
  // Checks the header against `limits` as read_header does; an EXR has every chunk of
  // every part and level decoded once by inkpass's checked reader first (OIIO reads EXR
  // through OpenEXR's C++ API, which is not safe on damaged chunks).
  explicit IdiffReader(const std::string& path, const ReadLimits& limits = {});
  int subimages() const { return int(mip_levels_.size()); }
  int mip_levels(int subimage) const { return mip_levels_.at(size_t(subimage)); }
  StoredImage read(int subimage = 0, int mip_level = 0) const;

 private:
  std::string path_;
  ReadLimits limits_;
  std::vector<int> mip_levels_;  // per subimage
};

// The same for a PNG, JPEG or TIFF file held in memory (a texture embedded in a .glb), with
// the same limits and errors; `name_for_errors` stands for the file in messages.
Image read_image_from_memory(const void* data, size_t size, const std::string& name_for_errors,
                             const ReadOptions& options = {});

struct WriteOptions {
  // EXR: file type per channel by full name; channels not listed use default_type.
  std::map<std::string, PixelType, std::less<>> channel_types;
  PixelType default_type = PixelType::half;
  Compression compression = Compression::zip;
  // Added to (and overriding) the image's own metadata.
  Metadata metadata;
  // Channels that hold data (IDs, masks): refused with a compression that would store them
  // lossily, rather than silently corrupted.
  std::vector<std::string> data_channels;

  // PNG/JPEG/TIFF: channels R,G,B[,A] (or one channel, grey) go through the OCIO display
  // transform; `data` writes values as they are (masks, data AOVs: never colour-converted).
  bool data = false;
  std::string display;  // empty: the config's default display
  std::string view;     // empty: the display's default view
  int bits = 8;         // 8 or 16 (PNG, TIFF); JPEG is always 8
  int jpeg_quality = 95;
  // PNG zlib level, 0 (stored: fastest, largest) .. 9 (smallest). 3 writes a 1080p frame in
  // half the time of libpng's default 6 for a file about 8% larger (performance.md).
  int png_compression = 3;

  // PNG/JPEG/TIFF: when set, gets the number of pixels with a NaN or an infinity in a
  // written channel, which an integer file cannot hold (NaN is written as 0, infinities
  // clamp to the range). EXR keeps such values as they are and leaves it 0.
  size_t* non_finite_pixels = nullptr;

  // Called between blocks of rows with the rows written so far; may throw to abandon the
  // write (interrupts; fault injection in tests). The partial file is then removed.
  std::function<void(int rows_done, int rows_total)> on_progress;

  // EXR: one part per layer (the channel name before its last dot; R, G, B, A, Z in
  // "rgba"), as Nuke and Arnold write AOVs: a reader decodes only the parts it needs. Zip
  // and zips only.
  bool exr_multipart = false;
  // EXR ZIP/ZIPS: encode through OpenEXR's own zlib path instead of libdeflate (for
  // benchmarks and tests).
  bool exr_zip_through_openexr = false;
  // PNG: encode through OIIO and libpng (serial) instead of inkpass's parallel encoder
  // (png_encoder.h); the same pixels, for benchmarks and tests.
  bool png_through_oiio = false;
};

// Writes by extension (.exr, .png, .jpg/.jpeg, .tif/.tiff) to a temporary file beside
// `path` and renames it into place: on any failure no file exists under `path` (an
// existing one is left untouched) and no temporary file is left behind.
void write_image(const Image& image, const std::string& path, const WriteOptions& options = {});

}  // namespace inkpass::io
