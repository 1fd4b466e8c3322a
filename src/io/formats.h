#pragma once
// Internal to io: one reader/writer pair per file family, dispatched by image_io.cpp.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>

#include "io/checked_file.h"
#include "io/image_io.h"

namespace inkpass::io::detail {

bool is_exr_file(const std::string& path);  // by magic number, not by name
bool has_exr_extension(const std::string& path);

ImageHeader read_exr_header(const std::string& path, const ReadLimits& limits);
Image read_exr(const std::string& path, const ReadOptions& options);
// Decodes every chunk of every part and level through the C core (exr_chunks.h) and keeps no
// pixel, so that a reader which trusts chunks (OIIO's, on OpenEXR's C++ API) never sees a
// damaged one. Parts the C core does not decode (DWAA, DWAB) are left to that reader.
void check_exr_chunks(const std::string& path, const ReadLimits& limits);
// Writers encode into `file` (a new temporary under AtomicOutput); the caller finishes it.
void write_exr(const Image& image, CheckedFile& file, const std::string& final_path,
               const WriteOptions& options);

ImageHeader read_oiio_header(const std::string& path, const ReadLimits& limits);
Image read_oiio(const std::string& path, const ReadOptions& options);
void write_oiio(const Image& image, CheckedFile& file, const std::string& final_path,
                const WriteOptions& options);

// Checks sizes from a header against limits; throws Failure(malformed_input) naming the file.
void check_limits(const std::string& path, int width, int height, size_t channels,
                  const ReadLimits& limits);

// The file lacks a channel that was asked for (exit 3, with a hint to list what it has).
[[noreturn]] void fail_channel_missing(const std::string& path, const std::string& channel,
                                       size_t channels_in_file);

// A float as an EXR uint sample: rounded to nearest, NaN as 0, clamped to [0, 2^32 - 256]
// (the largest float below 2^32).
inline uint32_t exr_uint_sample(float v) {
  const float f = std::isnan(v) ? 0.0f : std::clamp(v, 0.0f, 4294967040.0f);
  return uint32_t(std::nearbyint(f));
}

// Rows per block between progress callbacks in writers: big enough that the callback
// costs nothing, small enough that an interrupt is honoured within a few milliseconds.
inline constexpr int kWriteRowsPerBlock = 64;

}  // namespace inkpass::io::detail
