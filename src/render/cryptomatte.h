#pragma once
// Cryptomatte 1.2 object IDs (Psyop's "Cryptomatte Specification"): names hash to float IDs,
// a ranking pixel filter keeps each pixel's most covering IDs, and the image carries them as
// "<name>00", "<name>01", ... RGBA layers of (id, coverage, id, coverage) plus header metadata.
// The channels hold raw 32-bit float bit patterns: they must be stored as FLOAT, never HALF.

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "core/image.h"
#include "core/metadata.h"

namespace inkpass::render {

// MurmurHash3_x86_32 with seed 0 of the name's bytes (UTF-8).
uint32_t cryptomatte_hash(std::string_view name);
// The spec's uint32_to_float32 conversion: the hash's bits as a float, with the exponent's
// lowest bit flipped when the exponent is 0 or 255, so an ID is never denormal, zero, inf or NaN.
float cryptomatte_hash_to_float(uint32_t hash);
// cryptomatte_hash_to_float(cryptomatte_hash(name)): the value stored in the pixels.
float cryptomatte_id(std::string_view name);

// The layer's metadata key: the first 7 of the 8 hex digits of cryptomatte_id(layer_name)'s bits
// (as Psyop's reference layer_hash does; the spec requires at most 7 characters).
std::string cryptomatte_layer_key(std::string_view layer_name);
// The JSON manifest {"name":"<8 hex digits of the ID's float bits>",...}: names sorted bytewise,
// duplicates once, names JSON-escaped (non-ASCII UTF-8 is passed through as is).
std::string cryptomatte_manifest(const std::vector<std::string>& names);

struct CryptomatteLayers {
  std::string name = "CryptoObject";
  int levels = 6;  // ranks kept per pixel, two per RGBA layer
};

// The ranking filter of one pixel: sums the weights of the samples' IDs and ranks the IDs by
// coverage. Fixed capacity, no allocation: one per thread, clear()ed between pixels.
class CryptomattePixel {
 public:
  // Distinct IDs held; a pixel has at most this many levels.
  static constexpr int kCapacity = 64;

  // Adds one sample's weight (its filter weight times its opacity, normalized so a pixel's
  // weights sum to at most 1). Background (id 0, the spec's "no object") and weights that are
  // not positive are ignored. Once kCapacity distinct IDs are held, a new ID replaces the one of
  // least coverage if it weighs more, else it is dropped: exact up to kCapacity distinct IDs.
  void add(float id, float weight);
  // Writes the min(size(), max) best (id, coverage) pairs to out, by coverage descending and
  // ties by id ascending; returns how many it wrote.
  int resolve(std::pair<float, float>* out, int max) const;
  int size() const { return count_; }
  void clear() { count_ = 0; }

 private:
  // Not zero-filled: only the first count_ entries are ever read, and the renderer makes 16 of
  // these per 4x4 block (zeroing them was 1 GB of memset per 1080p frame).
  std::array<float, kCapacity> ids_;
  std::array<float, kCapacity> weights_;
  int count_ = 0;
};

// "CryptoObject00.R", ".G", ".B", ".A", "CryptoObject01.R", ...: (levels + 1) / 2 RGBA layers.
// Throws std::invalid_argument unless the name is non-empty and levels is in [1, kCapacity].
std::vector<std::string> cryptomatte_channel_names(const CryptomatteLayers& layers);

// The planes of an image's Cryptomatte channels, looked up once for per-pixel writes.
class CryptomatteChannels {
 public:
  // Throws std::out_of_range when a channel is missing (and as cryptomatte_channel_names).
  CryptomatteChannels(Image& image, const CryptomatteLayers& layers);
  int levels() const { return levels_; }

 private:
  friend void write_cryptomatte_pixel(const CryptomatteChannels&, int, int,
                                      const CryptomattePixel&);
  std::vector<Plane*> planes_;  // R, G, B, A of each layer, in rank order
  int levels_;
};

// Adds the zero-filled channels (all background) and returns their planes. Throws
// std::invalid_argument if one exists already.
CryptomatteChannels add_cryptomatte_channels(Image& image, const CryptomatteLayers& layers);
// Writes the pixel's ranks at (x, y), which must be inside the image; ranks it has no ID for (and
// the unused B, A of an odd last level) get id 0 and coverage 0.
void write_cryptomatte_pixel(const CryptomatteChannels& channels, int x, int y,
                             const CryptomattePixel& pixel);

// The same values for a buffer of the renderer's own layout: channel c of the layer (R, G, B, A
// of each RGBA layer in rank order, (levels + 1) / 2 layers) goes to out[c * stride].
void write_cryptomatte_ranks(const CryptomattePixel& pixel, int levels, float* out,
                             std::ptrdiff_t stride);

// cryptomatte/<key>/name, /hash ("MurmurHash3_32"), /conversion ("uint32_to_float32") and
// /manifest of the objects' names; throws as cryptomatte_channel_names.
Metadata cryptomatte_metadata(const CryptomatteLayers& layers,
                              const std::vector<std::string>& object_names);

}  // namespace inkpass::render
