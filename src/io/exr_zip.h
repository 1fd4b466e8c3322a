#pragma once
// EXR's ZIP and ZIPS chunk coding, done with libdeflate instead of OpenEXR 3.1's zlib.
//
// The format (OpenEXR's "Technical Introduction", internal_zip.c): a chunk's bytes, as the
// file lays them out, are split into the even-indexed and the odd-indexed bytes (even half
// first), each byte after the first replaced by (byte - previous + 128) mod 256, and the
// result deflated as one zlib stream. A chunk whose stream would not be smaller is stored
// raw; the reader tells the two apart by the packed size equalling the unpacked size.

#include <cstddef>
#include <cstdint>
#include <memory>

namespace inkpass::io::detail {

// A growable byte buffer that is never zero-filled (chunks are overwritten whole).
class ByteBuffer {
 public:
  uint8_t* reserve(size_t size) {
    if (size > capacity_) {
      data_ = std::make_unique_for_overwrite<uint8_t[]>(size);
      capacity_ = size;
    }
    return data_.get();
  }
  uint8_t* data() { return data_.get(); }

 private:
  std::unique_ptr<uint8_t[]> data_;
  size_t capacity_ = 0;
};

// Decodes one compressed chunk into `out` (exactly `unpacked_size` bytes). False when the
// stream is damaged or does not inflate to exactly that size.
bool zip_decode_chunk(const uint8_t* packed, size_t packed_size, uint8_t* out, size_t unpacked_size,
                      ByteBuffer& scratch);

// Encodes `raw` into `out` (room for raw_size bytes) at libdeflate `level` (1-12) and
// returns the bytes written: the zlib stream, or a copy of `raw` (as many bytes) when the
// stream would not be smaller, as the format asks.
size_t zip_encode_chunk(const uint8_t* raw, size_t raw_size, uint8_t* out, int level,
                        ByteBuffer& scratch);

}  // namespace inkpass::io::detail
