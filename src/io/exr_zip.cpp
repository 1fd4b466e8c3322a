// EXR ZIP/ZIPS chunk coding with libdeflate (see exr_zip.h for the format). The byte
// shuffles use SSE2, which every x86-64 CPU has; other CPUs take the scalar loops.

#include "io/exr_zip.h"

#include <libdeflate.h>

#include <cstring>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace inkpass::io::detail {
namespace {

struct DecompressorDeleter {
  void operator()(libdeflate_decompressor* d) const { libdeflate_free_decompressor(d); }
};
struct CompressorDeleter {
  void operator()(libdeflate_compressor* c) const { libdeflate_free_compressor(c); }
};

// libdeflate's (de)compressors are not thread-safe; one per thread and level, made once.
libdeflate_decompressor* thread_decompressor() {
  thread_local std::unique_ptr<libdeflate_decompressor, DecompressorDeleter> d(
      libdeflate_alloc_decompressor());
  return d.get();
}

libdeflate_compressor* thread_compressor(int level) {
  thread_local std::unique_ptr<libdeflate_compressor, CompressorDeleter> c;
  thread_local int made_level = -1;
  if (made_level != level) {
    c.reset(libdeflate_alloc_compressor(level));
    made_level = c ? level : -1;
  }
  return c.get();
}

// Undoes the predictor in place: s[i] = s[i-1] + s[i] - 128 (mod 256), s[0] kept.
void undo_predictor(uint8_t* s, size_t n) {
  if (n == 0) return;
  size_t i = 1;
  uint8_t previous = s[0];
#if defined(__SSE2__)
  // A running prefix sum 16 bytes at a time: subtract the 128 bias, add each lane's left
  // neighbours by shifts of 1, 2, 4 and 8 bytes, then the carry from the previous block.
  const __m128i bias = _mm_set1_epi8(char(-128));
  for (; i + 16 <= n; i += 16) {
    __m128i d = _mm_add_epi8(_mm_loadu_si128(reinterpret_cast<const __m128i*>(s + i)), bias);
    d = _mm_add_epi8(d, _mm_slli_si128(d, 1));
    d = _mm_add_epi8(d, _mm_slli_si128(d, 2));
    d = _mm_add_epi8(d, _mm_slli_si128(d, 4));
    d = _mm_add_epi8(d, _mm_slli_si128(d, 8));
    d = _mm_add_epi8(d, _mm_set1_epi8(char(previous)));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(s + i), d);
    previous = uint8_t(_mm_extract_epi16(d, 7) >> 8);
  }
#endif
  for (; i < n; ++i) {
    previous = uint8_t(previous + s[i] - 128);
    s[i] = previous;
  }
}

// out[2i] = s[i], out[2i+1] = s[(n+1)/2 + i]: the two halves back into file order.
void interleave_halves(const uint8_t* s, uint8_t* out, size_t n) {
  const uint8_t* even = s;
  const uint8_t* odd = s + (n + 1) / 2;
  size_t i = 0;
#if defined(__SSE2__)
  for (; i + 32 <= n; i += 32) {
    const __m128i a = _mm_loadu_si128(reinterpret_cast<const __m128i*>(even + i / 2));
    const __m128i b = _mm_loadu_si128(reinterpret_cast<const __m128i*>(odd + i / 2));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(out + i), _mm_unpacklo_epi8(a, b));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(out + i + 16), _mm_unpackhi_epi8(a, b));
  }
#endif
  for (; i < n; ++i) out[i] = (i % 2 == 0) ? even[i / 2] : odd[i / 2];
}

// The inverse: even bytes to the first half, odd bytes to the second.
void split_halves(const uint8_t* raw, uint8_t* s, size_t n) {
  uint8_t* even = s;
  uint8_t* odd = s + (n + 1) / 2;
  size_t i = 0;
#if defined(__SSE2__)
  const __m128i low_bytes = _mm_set1_epi16(0x00FF);
  for (; i + 32 <= n; i += 32) {
    const __m128i a = _mm_loadu_si128(reinterpret_cast<const __m128i*>(raw + i));
    const __m128i b = _mm_loadu_si128(reinterpret_cast<const __m128i*>(raw + i + 16));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(even + i / 2),
                     _mm_packus_epi16(_mm_and_si128(a, low_bytes), _mm_and_si128(b, low_bytes)));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(odd + i / 2),
                     _mm_packus_epi16(_mm_srli_epi16(a, 8), _mm_srli_epi16(b, 8)));
  }
#endif
  for (; i < n; ++i) (i % 2 == 0 ? even : odd)[i / 2] = raw[i];
}

// The predictor: out[i] = s[i] - s[i-1] + 128 (mod 256), out[0] = s[0].
void apply_predictor(const uint8_t* s, uint8_t* out, size_t n) {
  if (n == 0) return;
  out[0] = s[0];
  for (size_t i = 1; i < n; ++i) out[i] = uint8_t(s[i] - s[i - 1] + 128);
}

}  // namespace

bool zip_decode_chunk(const uint8_t* packed, size_t packed_size, uint8_t* out, size_t unpacked_size,
                      ByteBuffer& scratch) {
  uint8_t* s = scratch.reserve(unpacked_size);
  size_t inflated = 0;
  libdeflate_decompressor* d = thread_decompressor();
  if (d == nullptr) return false;
  if (libdeflate_zlib_decompress(d, packed, packed_size, s, unpacked_size, &inflated) !=
          LIBDEFLATE_SUCCESS ||
      inflated != unpacked_size) {
    return false;
  }
  undo_predictor(s, unpacked_size);
  interleave_halves(s, out, unpacked_size);
  return true;
}

size_t zip_encode_chunk(const uint8_t* raw, size_t raw_size, uint8_t* out, int level,
                        ByteBuffer& scratch) {
  uint8_t* split = scratch.reserve(2 * raw_size);
  uint8_t* predicted = split + raw_size;
  split_halves(raw, split, raw_size);
  apply_predictor(split, predicted, raw_size);
  size_t written = 0;
  if (libdeflate_compressor* c = thread_compressor(level)) {
    written = libdeflate_zlib_compress(c, predicted, raw_size, out, raw_size);
  }
  // 0: the stream did not fit in raw_size bytes, so it would not be smaller.
  if (written == 0 || written >= raw_size) {
    std::memcpy(out, raw, raw_size);
    return raw_size;
  }
  return written;
}

}  // namespace inkpass::io::detail
