// Parallel-strip PNG encoding (see png_encoder.h). The format is the PNG specification's
// (W3C, 2003): signature, IHDR, ancillary chunks, IDAT chunks whose concatenation is one
// zlib stream of the filtered rows (a filter-type byte, then the row), IEND.

#include "io/png_encoder.h"

#include <zlib.h>

#include <algorithm>
#include <array>
#include <cstdlib>
#include <cstring>
#include <memory>

#include "core/parallel.h"

namespace inkpass::io::detail {
namespace {

// Rows per strip: about 0.5 MB of 1080p RGBA8 each. A strip's stream starts with an empty
// window, which costs well under 1% of the file at this size (performance.md).
constexpr int kRowsPerStrip = 64;

void put_u32(std::string& out, uint32_t v) {
  const char b[4] = {char(v >> 24), char(v >> 16), char(v >> 8), char(v)};
  out.append(b, 4);
}

// One chunk: length, type, data, CRC-32 of type and data.
std::string chunk(const char* type, const std::string& data) {
  std::string out;
  put_u32(out, uint32_t(data.size()));
  out.append(type, 4);
  out += data;
  uLong crc = crc32(0L, reinterpret_cast<const Bytef*>(type), 4);
  crc = crc32(crc, reinterpret_cast<const Bytef*>(data.data()), uInt(data.size()));
  put_u32(out, uint32_t(crc));
  return out;
}

// Paeth's predictor (PNG 9.4), with p - a, p - b, p - c written out so the loops vectorise.
inline uint8_t paeth(uint8_t a, uint8_t b, uint8_t c) {
  const int pa = std::abs(int(b) - int(c));
  const int pb = std::abs(int(a) - int(c));
  const int pc = std::abs(int(a) + int(b) - 2 * int(c));
  return (pa <= pb && pa <= pc) ? a : (pb <= pc ? b : c);
}

// Filters one row (`row`; `up`, the row above, zeros for the first) into out[0] (the
// filter type) and out[1..]: each of the five filters is tried and the one whose bytes, read
// as signed, have the least sum of absolute values is kept (libpng's default heuristic).
// Each filter is its own loop, the first pixel (no left neighbour) apart, so they vectorise.
void filter_row(const uint8_t* row, const uint8_t* up, size_t n, size_t bpp, uint8_t* out,
                uint8_t* trial) {
  auto cost = [&](const uint8_t* v) {
    uint64_t sum = 0;
    for (size_t i = 0; i < n; ++i) sum += v[i] < 128 ? v[i] : 256 - v[i];
    return sum;
  };
  const size_t head = std::min(bpp, n);
  std::memcpy(out + 1, row, n);
  out[0] = 0;
  uint64_t best = cost(out + 1);
  auto keep_if_better = [&](uint8_t type) {
    const uint64_t c = cost(trial);
    if (c < best) {
      best = c;
      out[0] = type;
      std::memcpy(out + 1, trial, n);
    }
  };
  // Sub: the byte one pixel to the left.
  std::memcpy(trial, row, head);
  for (size_t i = head; i < n; ++i) trial[i] = uint8_t(row[i] - row[i - bpp]);
  keep_if_better(1);
  // Up: the byte above.
  for (size_t i = 0; i < n; ++i) trial[i] = uint8_t(row[i] - up[i]);
  keep_if_better(2);
  // Average of left and above.
  for (size_t i = 0; i < head; ++i) trial[i] = uint8_t(row[i] - up[i] / 2);
  for (size_t i = head; i < n; ++i)
    trial[i] = uint8_t(row[i] - uint8_t((unsigned(row[i - bpp]) + unsigned(up[i])) / 2));
  keep_if_better(3);
  // Paeth: whichever of left, above and upper-left is nearest left + above - upper-left.
  for (size_t i = 0; i < head; ++i) trial[i] = uint8_t(row[i] - paeth(0, up[i], 0));
  for (size_t i = head; i < n; ++i)
    trial[i] = uint8_t(row[i] - paeth(row[i - bpp], up[i], up[i - bpp]));
  keep_if_better(4);
}

struct Strip {
  std::vector<uint8_t> bytes;  // this strip's part of the zlib stream: its first `size` bytes
  size_t size = 0;
  uLong adler = 1;  // Adler-32 of its filtered rows
  size_t filtered_size = 0;
};

struct ZStream {
  z_stream z{};
  bool open = false;
  ~ZStream() {
    if (open) deflateEnd(&z);
  }
};

// Filters and deflates rows [y0, y1) (raw rows from y0 - 1 for the filters' row above).
void encode_strip(const PngLayout& layout, const PngRowSource& source, int y0, int y1, bool last,
                  Strip& strip, const std::string& final_path) {
  const size_t bytes_per_sample = size_t(layout.bits / 8);
  const size_t bpp = size_t(layout.channels) * bytes_per_sample;
  const size_t row_bytes = size_t(layout.width) * bpp;
  // raw: the row above the strip (zeros above the first), then the strip's rows. (The
  // unsigned row count keeps gcc 12's -O3 from warning about a negative size.)
  const size_t rows = unsigned(std::max(0, y1 - y0));
  std::vector<uint8_t> raw((rows + 1) * row_bytes);
  if (y0 > 0) source(y0 - 1, y0, raw.data(), true);
  source(y0, y1, raw.data() + row_bytes, false);
  if (layout.bits == 16) {  // PNG samples are big-endian
    for (size_t i = 0; i + 1 < raw.size(); i += 2) std::swap(raw[i], raw[i + 1]);
  }
  std::vector<uint8_t> filtered(rows * (row_bytes + 1));
  std::vector<uint8_t> trial(row_bytes);
  for (int y = y0; y < y1; ++y) {
    const uint8_t* row = raw.data() + size_t(y - y0 + 1) * row_bytes;
    const uint8_t* up = row - row_bytes;
    filter_row(row, up, row_bytes, bpp, filtered.data() + size_t(y - y0) * (row_bytes + 1),
               trial.data());
  }
  strip.filtered_size = filtered.size();
  strip.adler = adler32(1L, filtered.data(), uInt(filtered.size()));

  ZStream zs;
  // Raw deflate (no zlib header): the header and the Adler-32 are the whole stream's.
  if (deflateInit2(&zs.z, layout.zlib_level, Z_DEFLATED, -15, 8, Z_FILTERED) != Z_OK)
    fail_write(final_path, "zlib cannot start a deflate stream (out of memory)");
  zs.open = true;
  strip.bytes.resize(deflateBound(&zs.z, uLong(filtered.size())) + 16);
  zs.z.next_in = filtered.data();
  zs.z.avail_in = uInt(filtered.size());
  zs.z.next_out = strip.bytes.data();
  zs.z.avail_out = uInt(strip.bytes.size());
  // Not the last strip: a sync flush ends it on a byte boundary with no final block, so the
  // next strip's deflate data may follow it directly.
  const int rv = deflate(&zs.z, last ? Z_FINISH : Z_SYNC_FLUSH);
  if ((last && rv != Z_STREAM_END) || (!last && rv != Z_OK) || zs.z.avail_in != 0)
    fail_write(final_path,
               "zlib could not deflate rows " + std::to_string(y0) + "-" + std::to_string(y1 - 1));
  strip.size = strip.bytes.size() - zs.z.avail_out;
}

}  // namespace

void encode_png(const PngLayout& layout, const PngRowSource& source, CheckedFile& file,
                const std::string& final_path,
                const std::function<void(int rows_done, int rows_total)>& on_progress) {
  uint64_t at = 0;
  auto write = [&](const std::string& bytes) {
    file.write_at(bytes.data(), bytes.size(), at);
    at += bytes.size();
  };
  std::string header("\x89PNG\r\n\x1a\n", 8);
  std::string ihdr;
  put_u32(ihdr, uint32_t(layout.width));
  put_u32(ihdr, uint32_t(layout.height));
  static constexpr std::array<char, 5> kColourType = {0, 0, 4, 2, 6};  // by channel count
  ihdr += char(layout.bits);
  ihdr += kColourType[size_t(layout.channels)];
  ihdr += std::string(3, '\0');  // deflate, adaptive filtering, no interlace
  header += chunk("IHDR", ihdr);
  if (layout.srgb) {
    std::string gama;
    put_u32(gama, 45455);  // 1/2.2, as PNG asks beside an sRGB chunk
    header += chunk("gAMA", gama);
    header += chunk("sRGB", std::string(1, '\3'));  // the intent OIIO wrote (absolute)
    std::string chrm;
    for (uint32_t v : {31270u, 32900u, 64000u, 33000u, 30000u, 60000u, 15000u, 6000u})
      put_u32(chrm, v);  // D65 white and the Rec.709 primaries, x and y times 100000
    header += chunk("cHRM", chrm);
  }
  for (const auto& [keyword, value] : layout.text) {
    // tEXt: a Latin-1 keyword of 1-79 bytes, a null, the text; others are left out.
    if (keyword.empty() || keyword.size() > 79 || keyword.find('\0') != std::string::npos ||
        value.find('\0') != std::string::npos)
      continue;
    header += chunk("tEXt", keyword + '\0' + value);
  }
  write(header);

  // The zlib header: deflate, 32 KiB window, no dictionary; FCHECK makes it a multiple of 31.
  const int level_bits = layout.zlib_level <= 1 ? 0 : layout.zlib_level <= 5 ? 1 : 2;
  uint32_t cmf_flg = (0x78u << 8) | uint32_t(level_bits << 6);
  cmf_flg += 31 - cmf_flg % 31;
  const std::string zlib_header = {char(cmf_flg >> 8), char(cmf_flg & 0xff)};

  const int strips = (layout.height + kRowsPerStrip - 1) / kRowsPerStrip;
  const int per_block = std::max(1, thread_count()) * 2;
  uLong adler = 1;
  std::vector<Strip> block(size_t(std::min(per_block, strips)));
  for (int b0 = 0; b0 < strips; b0 += per_block) {
    const int b1 = std::min(strips, b0 + per_block);
    parallel_rows(b0, b1, 1, [&](int s0, int s1) {
      for (int s = s0; s < s1; ++s) {
        const int y0 = s * kRowsPerStrip, y1 = std::min(layout.height, y0 + kRowsPerStrip);
        encode_strip(layout, source, y0, y1, s == strips - 1, block[size_t(s - b0)], final_path);
      }
    });
    for (int s = b0; s < b1; ++s) {
      Strip& strip = block[size_t(s - b0)];
      adler = adler32_combine(adler, strip.adler, z_off_t(strip.filtered_size));
      std::string data(reinterpret_cast<const char*>(strip.bytes.data()), strip.size);
      if (s == 0) data.insert(0, zlib_header);
      if (s == strips - 1) put_u32(data, uint32_t(adler));
      write(chunk("IDAT", data));
      if (on_progress) on_progress(std::min(layout.height, (s + 1) * kRowsPerStrip), layout.height);
    }
  }
  write(chunk("IEND", {}));
}

}  // namespace inkpass::io::detail
