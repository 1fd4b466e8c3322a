// EXR parts read through OpenEXR's C core, ZIP/ZIPS through libdeflate (see exr_chunks.h).
//
// The C core gives the chunk table, the chunk leaders and thread-safe reads (pread) and
// writes, and decompresses RLE, PIZ, PXR24 and B44 (DWA stays on the C++ path, exr_io.cpp),
// checking that a chunk unpacks to exactly the size the header's channels declare. inkpass
// does the zip coding (exr_zip.cpp) and the unpacking of a chunk's bytes, which are, for
// each row of the chunk, each channel in channel-list order, that row's samples
// little-endian (half, float or uint). Only the wanted channels and the columns inside the
// display window are converted.

#include "io/exr_chunks.h"

#include <Imath/half.h>
#include <OpenEXR/openexr.h>
#include <tbb/enumerable_thread_specific.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <variant>

#include "core/diagnostics.h"
#include "core/parallel.h"
#include "io/exr_zip.h"
#include "io/formats.h"

namespace inkpass::io::detail {
namespace {

// The C core reports errors through a callback, on the thread that hit them; the message
// is read back on that thread right after the failing call.
thread_local std::string t_core_message;

void keep_core_message(exr_const_context_t, exr_result_t code, const char* message) {
  t_core_message = message ? message : exr_get_default_error_message(code);
}

std::string core_message(exr_result_t code) {
  std::string m = t_core_message.empty() ? exr_get_default_error_message(code) : t_core_message;
  t_core_message.clear();
  return m;
}

size_t sample_bytes(exr_pixel_type_t t) {
  return t == EXR_PIXEL_HALF ? 2 : 4;
}

// libdeflate level for writing: 4 makes files about the size of OpenEXR 3.1's zlib at its
// default, in a fraction of the time (performance.md).
constexpr int kZipLevel = 4;

// Converts `count` little-endian samples of file type `type` to float.
void convert_samples(const uint8_t* in, exr_pixel_type_t type, size_t count, float* out) {
  switch (type) {
    case EXR_PIXEL_HALF:
      for (size_t i = 0; i < count; ++i) {
        uint16_t bits = 0;
        std::memcpy(&bits, in + 2 * i, 2);
        out[i] = imath_half_to_float(bits);
      }
      return;
    case EXR_PIXEL_FLOAT:
      std::memcpy(out, in, count * sizeof(float));
      return;
    case EXR_PIXEL_UINT:
      for (size_t i = 0; i < count; ++i) {
        uint32_t u = 0;
        std::memcpy(&u, in + 4 * i, 4);
        out[i] = float(u);
      }
      return;
    default:
      return;
  }
}

// The bytes a B44/B44A decoder reads from a chunk of these channels: per channel in order,
// a half channel as 4x4 blocks of 14 bytes (3 for a flat block, marked by its third byte),
// any other raw. The C core stops when the pixels are filled, without checking that this is
// the chunk's size, so a compression flipped from ZIP to B44 decoded to garbage.
uint64_t b44_bytes_read(const uint8_t* packed, uint64_t size,
                        const exr_coding_channel_info_t* channels, int count) {
  uint64_t at = 0;
  for (int c = 0; c < count; ++c) {
    const exr_coding_channel_info_t& channel = channels[c];
    if (channel.data_type != EXR_PIXEL_HALF) {
      at +=
          uint64_t(channel.width) * uint64_t(channel.height) * uint64_t(channel.bytes_per_element);
      continue;
    }
    const uint64_t blocks = uint64_t((channel.width + 3) / 4) * uint64_t((channel.height + 3) / 4);
    for (uint64_t b = 0; b < blocks && at + 3 <= size; ++b)
      at += packed[at + 2] >= (13 << 2) ? 3 : 14;
  }
  return at;
}

// The C core's decoder for the chunks of one part, on one thread: its read and decompress
// steps, with buffers kept from chunk to chunk (a PIZ chunk of a 1080p AOV file is about
// 5 MB; fresh buffers for each made the read twice as slow).
class CoreDecoder {
 public:
  CoreDecoder(exr_const_context_t ctx, int part, exr_compression_t compression)
      : ctx_(ctx), part_(part), compression_(compression) {}
  ~CoreDecoder() {
    if (initialized_) exr_decoding_destroy(ctx_, &pipeline_);
  }
  CoreDecoder(const CoreDecoder&) = delete;
  CoreDecoder& operator=(const CoreDecoder&) = delete;

  // The chunk's bytes decompressed, valid until the next call; null with the C core's
  // message in `error` when the chunk does not decompress to exactly its pixels' size.
  const uint8_t* decompress(const exr_chunk_info_t& info, std::string& error) {
    exr_result_t rv = EXR_ERR_SUCCESS;
    if (!initialized_) {
      rv = exr_decoding_initialize(ctx_, part_, &info, &pipeline_);
      initialized_ = rv == EXR_ERR_SUCCESS;
      // The default read and decompress steps; no channel has an output pointer, and the
      // unpack step is dropped: inkpass converts the decompressed bytes itself.
      if (initialized_) exr_decoding_choose_default_routines(ctx_, part_, &pipeline_);
      pipeline_.unpack_and_convert_fn = nullptr;
    } else {
      rv = exr_decoding_update(ctx_, part_, &info, &pipeline_);
    }
    if (rv == EXR_ERR_SUCCESS && pipeline_.read_fn == nullptr) rv = EXR_ERR_INVALID_ARGUMENT;
    if (rv == EXR_ERR_SUCCESS) rv = exr_decoding_run(ctx_, part_, &pipeline_);
    if (rv != EXR_ERR_SUCCESS) {
      error = core_message(rv);
      return nullptr;
    }
    if ((compression_ == EXR_COMPRESSION_B44 || compression_ == EXR_COMPRESSION_B44A) &&
        b44_bytes_read(static_cast<const uint8_t*>(pipeline_.packed_buffer), info.packed_size,
                       pipeline_.channels, pipeline_.channel_count) != info.packed_size) {
      error = "its B44 blocks do not fill the chunk";
      return nullptr;
    }
    return static_cast<const uint8_t*>(pipeline_.unpacked_buffer);
  }

 private:
  exr_const_context_t ctx_;
  int part_;
  exr_compression_t compression_;
  exr_decode_pipeline_t pipeline_ = EXR_DECODE_PIPELINE_INITIALIZER;
  bool initialized_ = false;
};

// The per-thread buffers of one chunk's packed, unpacked and scratch bytes.
struct ChunkBuffers {
  ByteBuffer packed, unpacked, scratch;
};
ChunkBuffers& thread_buffers() {
  thread_local ChunkBuffers buffers;
  return buffers;
}

}  // namespace

ExrChunkReader::ExrChunkReader(const std::string& path, const ReadLimits& limits) : path_(path) {
  exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
  init.error_handler_fn = &keep_core_message;
  init.max_image_width = limits.max_width;
  init.max_image_height = limits.max_height;
  init.max_tile_width = limits.max_tile_size;
  init.max_tile_height = limits.max_tile_size;
  init.flags = EXR_CONTEXT_FLAG_SILENT_HEADER_PARSE;
  exr_context_t context = nullptr;
  const exr_result_t rv = exr_start_read(&context, path.c_str(), &init);
  if (rv != EXR_ERR_SUCCESS) {
    if (context) exr_finish(&context);
    fail_malformed(path, "exr-malformed", "cannot read the EXR header: " + core_message(rv));
  }
  context_ = context;
}

ExrChunkReader::~ExrChunkReader() {
  if (context_) exr_finish(&context_);
}

void ExrChunkReader::check_file_ends_with_its_chunks(int part, int first_row, int lines, int chunks,
                                                     int decoded_first, int decoded_last,
                                                     uint64_t decoded_end,
                                                     uint64_t file_size) const {
  int parts = 0;
  if (exr_get_count(context_, &parts) != EXR_ERR_SUCCESS || parts != 1) return;
  // The decoded chunks' end is known; only the leaders of the chunks outside the display
  // window are read here.
  uint64_t end = decoded_end;
  for (int chunk = 0; chunk < chunks; ++chunk) {
    if (chunk == decoded_first) chunk = decoded_last + 1;
    if (chunk >= chunks) break;
    exr_chunk_info_t info{};
    if (exr_read_scanline_chunk_info(context_, part, first_row + chunk * lines, &info) !=
        EXR_ERR_SUCCESS) {
      fail_malformed(path_, "exr-truncated",
                     "cannot decode the pixels (truncated or corrupt): " +
                         core_message(EXR_ERR_CORRUPT_CHUNK));
    }
    end = std::max(end, info.data_offset + info.packed_size);
  }
  if (end != file_size) {
    fail_malformed(path_, "exr-malformed",
                   "the file holds " + std::to_string(file_size - std::min(end, file_size)) +
                       " bytes after the last chunk its header declares: the header's data "
                       "window or compression does not match its pixels");
  }
}

bool ExrChunkReader::decodes(int part) const {
  exr_compression_t compression = EXR_COMPRESSION_NONE;
  exr_storage_t storage = EXR_STORAGE_SCANLINE;
  if (exr_get_compression(context_, part, &compression) != EXR_ERR_SUCCESS ||
      exr_get_storage(context_, part, &storage) != EXR_ERR_SUCCESS) {
    return false;
  }
  // DWAA and DWAB stay on the C++ path: OpenEXR 3.1.5's C core fails to decompress DWA
  // chunks its own C++ library wrote (ExrZip.DecodesEveryCorpusFile... found it).
  return compression < EXR_COMPRESSION_LAST_TYPE && compression != EXR_COMPRESSION_DWAA &&
         compression != EXR_COMPRESSION_DWAB &&
         (storage == EXR_STORAGE_SCANLINE || storage == EXR_STORAGE_TILED);
}

void ExrChunkReader::read_part(int part,
                               const std::vector<std::pair<std::string, std::string>>& channels,
                               int display_x, int display_y, Image& image, int level_x,
                               int level_y) const {
  exr_const_context_t ctx = context_;
  auto fail = [&](const std::string& message) {
    fail_malformed(path_, "exr-truncated",
                   "cannot decode the pixels (truncated or corrupt): " + message);
  };
  auto check = [&](exr_result_t rv) {
    if (rv != EXR_ERR_SUCCESS) fail(core_message(rv));
  };

  const exr_attr_chlist_t* list = nullptr;
  exr_attr_box2i_t dw{};
  exr_storage_t storage = EXR_STORAGE_SCANLINE;
  exr_compression_t compression = EXR_COMPRESSION_NONE;
  check(exr_get_channels(ctx, part, &list));
  check(exr_get_data_window(ctx, part, &dw));
  check(exr_get_storage(ctx, part, &storage));
  check(exr_get_compression(ctx, part, &compression));
  const bool zip = compression == EXR_COMPRESSION_ZIP || compression == EXR_COMPRESSION_ZIPS;
  if (level_x != 0 || level_y != 0) {
    // A level's pixels start at the data window's corner (OpenEXR has no window per level).
    int32_t level_width = 0, level_height = 0;
    if (storage != EXR_STORAGE_TILED) fail("a scanline part has no MIP levels");
    check(exr_get_level_sizes(ctx, part, level_x, level_y, &level_width, &level_height));
    dw.max.x = dw.min.x + level_width - 1;
    dw.max.y = dw.min.y + level_height - 1;
  }

  // Per file channel: its type and the plane it fills (null: skipped).
  struct FileChannel {
    exr_pixel_type_t type;
    Plane* plane;
  };
  std::vector<FileChannel> file_channels;
  size_t pixel_bytes = 0;
  for (int c = 0; c < list->num_channels; ++c) {
    const exr_attr_chlist_entry_t& e = list->entries[c];
    if (e.x_sampling != 1 || e.y_sampling != 1 ||
        (e.pixel_type != EXR_PIXEL_HALF && e.pixel_type != EXR_PIXEL_FLOAT &&
         e.pixel_type != EXR_PIXEL_UINT)) {
      fail_malformed(path_, "exr-malformed",
                     "channel '" + std::string(e.name.str) + "' has an unsupported layout");
    }
    Plane* plane = nullptr;
    for (const auto& [file_name, image_name] : channels)
      if (file_name == e.name.str && image.has_channel(image_name))
        plane = &image.plane(image_name);
    file_channels.push_back({e.pixel_type, plane});
    pixel_bytes += sample_bytes(e.pixel_type);
  }

  // The display window in file coordinates, clipped to the data window.
  const int x0 = std::max(dw.min.x, display_x),
            x1 = std::min(dw.max.x + 1, display_x + image.width());
  const int y0 = std::max(dw.min.y, display_y),
            y1 = std::min(dw.max.y + 1, display_y + image.height());
  if (x0 >= x1 || y0 >= y1) return;
  std::error_code size_error;
  const uint64_t file_size = std::filesystem::file_size(path_, size_error);
  if (size_error) fail("cannot stat the file: " + size_error.message());

  // One C core decoder per thread, destroyed with this call (while the context lives).
  tbb::enumerable_thread_specific<CoreDecoder> core_decoders(ctx, part, compression);
  // The furthest byte a decoded chunk reaches, for check_file_ends_with_its_chunks.
  std::atomic<uint64_t> decoded_end{0};
  // Decodes the chunk `info`, whose pixels start at (chunk_x, chunk_y) in file coordinates.
  auto decode_chunk = [&](const exr_chunk_info_t& info, int chunk_x, int chunk_y) {
    const uint64_t expected = uint64_t(info.width) * uint64_t(info.height) * uint64_t(pixel_bytes);
    if (info.width <= 0 || info.height <= 0 || info.unpacked_size != expected ||
        info.packed_size == 0 || info.packed_size > file_size) {
      fail("chunk " + std::to_string(info.idx) + " declares sizes its pixels do not have");
    }
    // A chunk whose packed size is its unpacked size is stored raw, whatever the
    // compression (as OpenEXR writes a chunk that does not shrink).
    const bool raw = info.packed_size == info.unpacked_size;
    const uint64_t chunk_end = info.data_offset + info.packed_size;
    for (uint64_t seen = decoded_end.load(std::memory_order_relaxed);
         seen < chunk_end && !decoded_end.compare_exchange_weak(seen, chunk_end);) {
    }
    if (!raw && compression == EXR_COMPRESSION_NONE) {
      fail("chunk " + std::to_string(info.idx) + " is uncompressed but holds " +
           std::to_string(info.packed_size) + " bytes for pixels of " +
           std::to_string(info.unpacked_size));
    }
    const uint8_t* bytes = nullptr;
    if (raw || zip) {
      ChunkBuffers& buffers = thread_buffers();
      uint8_t* packed = buffers.packed.reserve(info.packed_size);
      check(exr_read_chunk(ctx, part, &info, packed));
      bytes = packed;
      if (!raw) {
        uint8_t* unpacked = buffers.unpacked.reserve(info.unpacked_size);
        if (!zip_decode_chunk(packed, info.packed_size, unpacked, info.unpacked_size,
                              buffers.scratch)) {
          fail("chunk " + std::to_string(info.idx) + " does not inflate to its pixels");
        }
        bytes = unpacked;
      }
    } else {
      std::string error;
      bytes = core_decoders.local().decompress(info, error);
      if (bytes == nullptr)
        fail("chunk " + std::to_string(info.idx) + " does not decompress to its pixels: " + error);
    }
    const int cx0 = std::max(chunk_x, x0), cx1 = std::min(chunk_x + info.width, x1);
    for (int r = 0; r < info.height; ++r) {
      const int y = chunk_y + r;
      const bool row_inside = y >= y0 && y < y1 && cx0 < cx1;
      for (const FileChannel& fc : file_channels) {
        const size_t bytes_per = sample_bytes(fc.type);
        if (row_inside && fc.plane) {
          convert_samples(bytes + size_t(cx0 - chunk_x) * bytes_per, fc.type, size_t(cx1 - cx0),
                          fc.plane->row(y - display_y) + (cx0 - display_x));
        }
        bytes += size_t(info.width) * bytes_per;
      }
    }
  };

  if (storage == EXR_STORAGE_SCANLINE) {
    int32_t lines = 1;
    check(exr_get_scanlines_per_chunk(ctx, part, &lines));
    if (lines < 1) fail("the part has no scanlines per chunk");
    const int first = (y0 - dw.min.y) / lines, last = (y1 - 1 - dw.min.y) / lines;
    // The first chunk alone reads the chunk table, which the C core loads on first use.
    auto run = [&](int chunk) {
      exr_chunk_info_t info{};
      check(exr_read_scanline_chunk_info(ctx, part, dw.min.y + chunk * lines, &info));
      decode_chunk(info, dw.min.x, info.start_y);
    };
    run(first);
    // About 64 rows per task: 4 zip chunks, 64 zips chunks.
    parallel_rows(first + 1, last + 1, std::max(1, 64 / lines), [&](int c0, int c1) {
      for (int c = c0; c < c1; ++c) run(c);
    });
    check_file_ends_with_its_chunks(part, dw.min.y, lines, (dw.max.y - dw.min.y) / lines + 1, first,
                                    last, decoded_end.load(), file_size);
    return;
  }

  uint32_t tile_w = 0, tile_h = 0;
  exr_tile_level_mode_t level_mode{};
  exr_tile_round_mode_t round_mode{};
  check(exr_get_tile_descriptor(ctx, part, &tile_w, &tile_h, &level_mode, &round_mode));
  if (tile_w == 0 || tile_h == 0) fail("the part has an empty tile size");
  const int tiles_x0 = (x0 - dw.min.x) / int(tile_w), tiles_x1 = (x1 - 1 - dw.min.x) / int(tile_w);
  const int tiles_y0 = (y0 - dw.min.y) / int(tile_h), tiles_y1 = (y1 - 1 - dw.min.y) / int(tile_h);
  const int across = tiles_x1 - tiles_x0 + 1;
  const int count = across * (tiles_y1 - tiles_y0 + 1);
  auto run = [&](int t) {
    const int tx = tiles_x0 + t % across, ty = tiles_y0 + t / across;
    exr_chunk_info_t info{};
    check(exr_read_tile_chunk_info(ctx, part, tx, ty, level_x, level_y, &info));
    decode_chunk(info, dw.min.x + tx * int(tile_w), dw.min.y + ty * int(tile_h));
  };
  run(0);
  parallel_rows(1, count, 4, [&](int t0, int t1) {
    for (int t = t0; t < t1; ++t) run(t);
  });
}

std::vector<std::pair<int, int>> ExrChunkReader::levels(int part) const {
  exr_storage_t storage = EXR_STORAGE_SCANLINE;
  if (exr_get_storage(context_, part, &storage) != EXR_ERR_SUCCESS || storage != EXR_STORAGE_TILED)
    return {{0, 0}};
  uint32_t tile_w = 0, tile_h = 0;
  exr_tile_level_mode_t level_mode{};
  exr_tile_round_mode_t round_mode{};
  int32_t levels_x = 1, levels_y = 1;
  if (exr_get_tile_descriptor(context_, part, &tile_w, &tile_h, &level_mode, &round_mode) !=
          EXR_ERR_SUCCESS ||
      exr_get_tile_levels(context_, part, &levels_x, &levels_y) != EXR_ERR_SUCCESS) {
    fail_malformed(path_, "exr-malformed",
                   "the tile description of part " + std::to_string(part) + " cannot be read");
  }
  std::vector<std::pair<int, int>> out;
  if (level_mode == EXR_TILE_RIPMAP_LEVELS) {
    for (int y = 0; y < levels_y; ++y)
      for (int x = 0; x < levels_x; ++x) out.emplace_back(x, y);
  } else {
    for (int m = 0; m < std::max(1, levels_x); ++m) out.emplace_back(m, m);
  }
  return out;
}

void ExrChunkReader::check_every_chunk(int part) const {
  exr_attr_box2i_t dw{};
  if (exr_get_data_window(context_, part, &dw) != EXR_ERR_SUCCESS)
    fail_malformed(path_, "exr-malformed",
                   "the data window of part " + std::to_string(part) + " cannot be read");
  for (const auto& [x, y] : levels(part)) {
    int32_t width = dw.max.x - dw.min.x + 1, height = dw.max.y - dw.min.y + 1;
    if ((x != 0 || y != 0) &&
        exr_get_level_sizes(context_, part, x, y, &width, &height) != EXR_ERR_SUCCESS)
      fail_malformed(path_, "exr-malformed",
                     "a MIP level of part " + std::to_string(part) + " has no size");
    Image no_channels(width, height);  // every chunk decoded, no pixel kept
    read_part(part, {}, dw.min.x, dw.min.y, no_channels, x, y);
  }
}

namespace {

// Sets one metadata entry as a header attribute; a name the header already holds with
// another type (a standard attribute, or the image's own entry) is an error.
void set_attribute(exr_context_t ctx, int part, const std::string& name, const MetadataValue& value,
                   const std::string& path) {
  const exr_result_t rv = std::visit(
      [&](const auto& v) -> exr_result_t {
        using T = std::decay_t<decltype(v)>;
        if constexpr (std::is_same_v<T, std::string>) {
          return exr_attr_set_string(ctx, part, name.c_str(), v.c_str());
        } else if constexpr (std::is_same_v<T, int>) {
          return exr_attr_set_int(ctx, part, name.c_str(), v);
        } else if constexpr (std::is_same_v<T, float>) {
          return exr_attr_set_float(ctx, part, name.c_str(), v);
        } else if constexpr (std::is_same_v<T, Matrix44>) {
          exr_attr_m44f_t m{};
          std::copy(v.begin(), v.end(), m.m);
          return exr_attr_set_m44f(ctx, part, name.c_str(), &m);
        } else {
          const auto& xy = v.xy;
          const exr_attr_chromaticities_t c{xy[0], xy[1], xy[2], xy[3], xy[4], xy[5], xy[6], xy[7]};
          return exr_attr_set_chromaticities(ctx, part, name.c_str(), &c);
        }
      },
      value);
  if (rv != EXR_ERR_SUCCESS) {
    throw Failure(
        {Severity::error,
         "metadata-type",
         "metadata '" + name + "' has the wrong type for that attribute: " + core_message(rv),
         {path},
         {}},
        ExitCode::usage);
  }
}

int64_t write_to_checked_file(exr_const_context_t, void* user, const void* buffer, uint64_t size,
                              uint64_t offset, exr_stream_error_func_ptr_t) {
  // A failed write is kept by the CheckedFile for finish(); the encoder runs on.
  static_cast<CheckedFile*>(user)->write_at(buffer, size_t(size), offset);
  return int64_t(size);
}

exr_pixel_type_t to_core(PixelType t) {
  switch (t) {
    case PixelType::half:
      return EXR_PIXEL_HALF;
    case PixelType::float32:
      return EXR_PIXEL_FLOAT;
    case PixelType::uint32:
      return EXR_PIXEL_UINT;
  }
  return EXR_PIXEL_HALF;
}

// Packs rows [y0, y1) in file layout: for each row, each channel, its samples.
void pack_rows(const std::vector<ExrOutputChannel>& channels, int width, int y0, int y1,
               uint8_t* out) {
  for (int y = y0; y < y1; ++y) {
    for (const ExrOutputChannel& c : channels) {
      const float* v = c.channel->plane.row(y);
      switch (c.type) {
        case PixelType::float32:
          std::memcpy(out, v, size_t(width) * sizeof(float));
          out += size_t(width) * sizeof(float);
          break;
        case PixelType::half:
          for (int x = 0; x < width; ++x, out += 2) {
            const uint16_t bits = half(v[x]).bits();
            std::memcpy(out, &bits, 2);
          }
          break;
        case PixelType::uint32:
          for (int x = 0; x < width; ++x, out += 4) {
            const uint32_t u = exr_uint_sample(v[x]);
            std::memcpy(out, &u, 4);
          }
          break;
      }
    }
  }
}

}  // namespace

void write_exr_zip(const Image& image, std::vector<ExrOutputPart> parts, CheckedFile& file,
                   const std::string& final_path, const WriteOptions& options) {
  // The file stores channels sorted by name (byte order), and their samples in that order.
  for (ExrOutputPart& part : parts)
    std::sort(part.channels.begin(), part.channels.end(),
              [](const ExrOutputChannel& a, const ExrOutputChannel& b) {
                return a.channel->name < b.channel->name;
              });
  const int width = image.width(), height = image.height();
  const exr_compression_t compression =
      options.compression == Compression::zips ? EXR_COMPRESSION_ZIPS : EXR_COMPRESSION_ZIP;
  const int lines = compression == EXR_COMPRESSION_ZIPS ? 1 : 16;

  exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
  init.error_handler_fn = &keep_core_message;
  init.user_data = &file;
  init.write_fn = &write_to_checked_file;
  exr_context_t ctx = nullptr;
  auto fail = [&](exr_result_t rv) {
    fail_write(final_path, "cannot write EXR: " + core_message(rv));
  };
  if (const exr_result_t rv =
          exr_start_write(&ctx, final_path.c_str(), EXR_WRITE_FILE_DIRECTLY, &init);
      rv != EXR_ERR_SUCCESS) {
    fail(rv);
  }
  struct Finish {
    exr_context_t* ctx;
    ~Finish() {
      if (*ctx) exr_finish(ctx);
    }
  } finish{&ctx};
  auto check = [&](exr_result_t rv) {
    if (rv != EXR_ERR_SUCCESS) fail(rv);
  };
  // Every part has the same windows; the metadata (camera, Cryptomatte manifest) goes into
  // each, so a reader that looks at any one part finds it.
  for (const ExrOutputPart& p : parts) {
    int index = 0;
    check(exr_add_part(ctx, p.name.c_str(), EXR_STORAGE_SCANLINE, &index));
    check(exr_initialize_required_attr_simple(ctx, index, width, height, compression));
    for (const ExrOutputChannel& c : p.channels) {
      check(exr_add_channel(ctx, index, c.channel->name.c_str(), to_core(c.type),
                            EXR_PERCEPTUALLY_LOGARITHMIC, 1, 1));
    }
    for (const Metadata* m : {&image.metadata(), &options.metadata})
      for (const auto& [name, value] : *m) set_attribute(ctx, index, name, value, final_path);
  }
  check(exr_write_header(ctx));

  const int chunk_count = (height + lines - 1) / lines;
  // Blocks of kWriteRowsPerBlock rows per thread: deflated in parallel, then written in
  // order (the C core takes the parts in order, and each part's chunks in order), with a
  // progress call after every kWriteRowsPerBlock rows of a part written.
  const int chunks_per_task = std::max(1, kWriteRowsPerBlock / lines);
  const int chunks_per_block = chunks_per_task * std::max(1, thread_count());
  const int rows_total = height * int(parts.size());
  struct Encoded {
    ByteBuffer bytes;
    size_t size = 0;
  };
  std::vector<Encoded> encoded(size_t(std::min(chunks_per_block, chunk_count)));
  for (size_t part = 0; part < parts.size(); ++part) {
    const std::vector<ExrOutputChannel>& channels = parts[part].channels;
    size_t row_bytes = 0;
    for (const ExrOutputChannel& c : channels)
      row_bytes += size_t(width) * sample_bytes(to_core(c.type));
    for (int block = 0; block < chunk_count; block += chunks_per_block) {
      const int block_end = std::min(chunk_count, block + chunks_per_block);
      parallel_rows(block, block_end, chunks_per_task, [&](int c0, int c1) {
        ChunkBuffers& buffers = thread_buffers();
        for (int c = c0; c < c1; ++c) {
          const int y0 = c * lines, y1 = std::min(height, y0 + lines);
          const size_t raw_size = size_t(y1 - y0) * row_bytes;
          uint8_t* raw = buffers.unpacked.reserve(raw_size);
          pack_rows(channels, width, y0, y1, raw);
          Encoded& e = encoded[size_t(c - block)];
          e.size = zip_encode_chunk(raw, raw_size, e.bytes.reserve(raw_size), kZipLevel,
                                    buffers.scratch);
        }
      });
      for (int c = block; c < block_end; ++c) {
        Encoded& e = encoded[size_t(c - block)];
        check(exr_write_scanline_chunk(ctx, int(part), c * lines, e.bytes.data(), e.size));
        const int rows_done = std::min(height, (c + 1) * lines);
        if (options.on_progress && (rows_done % kWriteRowsPerBlock == 0 || rows_done == height))
          options.on_progress(int(part) * height + rows_done, rows_total);
      }
    }
  }
  exr_context_t done = ctx;
  ctx = nullptr;
  check(exr_finish(&done));
}

}  // namespace inkpass::io::detail
