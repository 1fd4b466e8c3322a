// Cryptomatte, after Psyop's "Cryptomatte Specification" 1.2.0 (github.com/Psyop/Cryptomatte,
// specification/):
//   hash      = MurmurHash3_x86_32(UTF-8 name, seed 0)
//   exp       = (hash >> 23) & 255;  if (exp == 0 || exp == 255) hash ^= 1 << 23
//   id        = bit_cast<float>(hash)         (never denormal, zero, inf or NaN)
//   manifest  = {"name":"%08x of id's bits",...}
//   key       = first 7 of those 8 hex digits for the layer's name (the spec asks for at most 7
//               characters, suggesting a hash of the name; this is Psyop's own layer_hash)
//   metadata  = cryptomatte/<key>/{name, hash = MurmurHash3_32, conversion = uint32_to_float32,
//               manifest}
//   <name>NN  = RGBA (id, coverage, id, coverage) of ranks 2NN and 2NN+1, where the ranking filter
//               sums the weights of each ID over a pixel's samples and sorts by that coverage.

#include "render/cryptomatte.h"

#include <algorithm>
#include <bit>
#include <numeric>
#include <stdexcept>

namespace inkpass::render {
namespace {

constexpr char kHexDigits[] = "0123456789abcdef";

uint32_t load_le32(const unsigned char* p) {
  return uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 | uint32_t(p[3]) << 24;
}

uint32_t mix_block(uint32_t k) {
  k *= 0xcc9e2d51u;
  k = std::rotl(k, 15);
  return k * 0x1b873593u;
}

std::string hex8(uint32_t bits) {
  std::string s(8, '0');
  for (int i = 7; i >= 0; --i, bits >>= 4) s[std::size_t(i)] = kHexDigits[bits & 15];
  return s;
}

// JSON string: quote and backslash escaped, control characters as \u00XX, all else as is.
void append_json_string(std::string& out, std::string_view s) {
  out += '"';
  for (const char c : s) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (u < 0x20) {
      out += "\\u00";
      out += kHexDigits[u >> 4];
      out += kHexDigits[u & 15];
    } else {
      out += c;
    }
  }
  out += '"';
}

void validate(const CryptomatteLayers& layers) {
  if (layers.name.empty()) throw std::invalid_argument("cryptomatte layer name is empty");
  if (layers.levels < 1 || layers.levels > CryptomattePixel::kCapacity)
    throw std::invalid_argument("cryptomatte levels must be in [1, " +
                                std::to_string(CryptomattePixel::kCapacity) + "], not " +
                                std::to_string(layers.levels));
}

}  // namespace

uint32_t cryptomatte_hash(std::string_view name) {
  const auto* data = reinterpret_cast<const unsigned char*>(name.data());
  const std::size_t blocks = name.size() / 4;
  uint32_t h = 0;  // seed
  for (std::size_t i = 0; i < blocks; ++i) {
    h ^= mix_block(load_le32(data + 4 * i));
    h = std::rotl(h, 13);
    h = h * 5 + 0xe6546b64u;
  }
  const unsigned char* tail = data + 4 * blocks;
  uint32_t k = 0;
  switch (name.size() & 3) {
    case 3:
      k ^= uint32_t(tail[2]) << 16;
      [[fallthrough]];
    case 2:
      k ^= uint32_t(tail[1]) << 8;
      [[fallthrough]];
    case 1:
      k ^= tail[0];
      h ^= mix_block(k);
      break;
    default:
      break;
  }
  h ^= static_cast<uint32_t>(name.size());  // the reference takes the length as a 32-bit int
  h ^= h >> 16;
  h *= 0x85ebca6bu;
  h ^= h >> 13;
  h *= 0xc2b2ae35u;
  h ^= h >> 16;
  return h;
}

float cryptomatte_hash_to_float(uint32_t hash) {
  const uint32_t exponent = (hash >> 23) & 255;
  if (exponent == 0 || exponent == 255) hash ^= 1u << 23;
  return std::bit_cast<float>(hash);
}

float cryptomatte_id(std::string_view name) {
  return cryptomatte_hash_to_float(cryptomatte_hash(name));
}

std::string cryptomatte_layer_key(std::string_view layer_name) {
  return hex8(std::bit_cast<uint32_t>(cryptomatte_id(layer_name))).substr(0, 7);
}

std::string cryptomatte_manifest(const std::vector<std::string>& names) {
  std::vector<std::string_view> sorted(names.begin(), names.end());
  std::sort(sorted.begin(), sorted.end());
  sorted.erase(std::unique(sorted.begin(), sorted.end()), sorted.end());
  std::string json = "{";
  for (const std::string_view name : sorted) {
    if (json.size() > 1) json += ',';
    append_json_string(json, name);
    json += ":\"" + hex8(std::bit_cast<uint32_t>(cryptomatte_id(name))) + '"';
  }
  return json + '}';
}

void CryptomattePixel::add(float id, float weight) {
  if (id == 0.0f || !(weight > 0.0f)) return;
  for (int i = 0; i < count_; ++i) {
    if (ids_[std::size_t(i)] == id) {
      weights_[std::size_t(i)] += weight;
      return;
    }
  }
  if (count_ < kCapacity) {
    ids_[std::size_t(count_)] = id;
    weights_[std::size_t(count_)] = weight;
    ++count_;
    return;
  }
  // Full: the weakest entry (the larger id among equals, as it would rank last) may give way.
  std::size_t weakest = 0;
  for (std::size_t i = 1; i < std::size_t(kCapacity); ++i) {
    if (weights_[i] < weights_[weakest] ||
        (weights_[i] == weights_[weakest] && ids_[i] > ids_[weakest]))
      weakest = i;
  }
  if (weight > weights_[weakest]) {
    ids_[weakest] = id;
    weights_[weakest] = weight;
  }
}

int CryptomattePixel::resolve(std::pair<float, float>* out, int max) const {
  const int n = std::clamp(max, 0, count_);
  if (count_ <= 1) {  // one ID (every pixel at 1 spp) or none: nothing to rank
    if (n == 1) out[0] = {ids_[0], weights_[0]};
    return n;
  }
  std::array<int, kCapacity> order;
  std::iota(order.begin(), order.begin() + count_, 0);
  std::partial_sort(order.begin(), order.begin() + n, order.begin() + count_, [&](int a, int b) {
    const float wa = weights_[std::size_t(a)], wb = weights_[std::size_t(b)];
    return wa != wb ? wa > wb : ids_[std::size_t(a)] < ids_[std::size_t(b)];
  });
  for (int i = 0; i < n; ++i) {
    const auto k = std::size_t(order[std::size_t(i)]);
    out[i] = {ids_[k], weights_[k]};
  }
  return n;
}

std::vector<std::string> cryptomatte_channel_names(const CryptomatteLayers& layers) {
  validate(layers);
  std::vector<std::string> names;
  const int count = (layers.levels + 1) / 2;
  for (int layer = 0; layer < count; ++layer) {
    const std::string prefix = layers.name + char('0' + layer / 10) + char('0' + layer % 10) + '.';
    for (const char* channel : {"R", "G", "B", "A"}) names.push_back(prefix + channel);
  }
  return names;
}

CryptomatteChannels::CryptomatteChannels(Image& image, const CryptomatteLayers& layers)
    : levels_(layers.levels) {
  for (const std::string& name : cryptomatte_channel_names(layers))
    planes_.push_back(&image.plane(name));
}

CryptomatteChannels add_cryptomatte_channels(Image& image, const CryptomatteLayers& layers) {
  const std::vector<std::string> names = cryptomatte_channel_names(layers);
  for (const std::string& name : names) {
    if (image.has_channel(name))
      throw std::invalid_argument("cryptomatte channel '" + name + "' already exists");
  }
  for (const std::string& name : names) image.add_channel(name);
  return CryptomatteChannels(image, layers);
}

namespace {
// Calls put(rank, id, coverage) for each of the 2 * ((levels + 1) / 2) ranks the channels
// hold, with 0, 0 for ranks the pixel has no ID for.
template <class Put>
void for_each_rank(const CryptomattePixel& pixel, int levels, Put put) {
  // Room for `levels` ranks only: zero-constructing kCapacity pairs for every pixel was a
  // fifth of a 1080p render. More than 8 levels are rare: a per-thread buffer holds those.
  constexpr int kInlineLevels = 8;
  std::pair<float, float> inline_ranks[kInlineLevels];
  thread_local std::vector<std::pair<float, float>> many_ranks;
  std::pair<float, float>* ranks = inline_ranks;
  if (levels > kInlineLevels) {
    many_ranks.resize(std::size_t(levels));
    ranks = many_ranks.data();
  }
  const int n = pixel.resolve(ranks, levels);
  const int slots = (levels + 1) / 2 * 2;
  for (int rank = 0; rank < slots; ++rank) {
    const bool held = rank < n;
    put(rank, held ? ranks[rank].first : 0.0f, held ? ranks[rank].second : 0.0f);
  }
}
}  // namespace

void write_cryptomatte_pixel(const CryptomatteChannels& channels, int x, int y,
                             const CryptomattePixel& pixel) {
  for_each_rank(pixel, channels.levels_, [&](int rank, float id, float coverage) {
    channels.planes_[std::size_t(2 * rank)]->at(x, y) = id;
    channels.planes_[std::size_t(2 * rank + 1)]->at(x, y) = coverage;
  });
}

void write_cryptomatte_ranks(const CryptomattePixel& pixel, int levels, float* out,
                             std::ptrdiff_t stride) {
  for_each_rank(pixel, levels, [&](int rank, float id, float coverage) {
    out[std::ptrdiff_t(2 * rank) * stride] = id;
    out[std::ptrdiff_t(2 * rank + 1) * stride] = coverage;
  });
}

Metadata cryptomatte_metadata(const CryptomatteLayers& layers,
                              const std::vector<std::string>& object_names) {
  validate(layers);
  const std::string prefix = "cryptomatte/" + cryptomatte_layer_key(layers.name) + '/';
  return Metadata{
      {prefix + "name", layers.name},
      {prefix + "hash", std::string("MurmurHash3_32")},
      {prefix + "conversion", std::string("uint32_to_float32")},
      {prefix + "manifest", cryptomatte_manifest(object_names)},
  };
}

}  // namespace inkpass::render
