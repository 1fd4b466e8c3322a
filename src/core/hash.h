#pragma once
// A 64-bit content hash for the compositor's hash-then-compute cache (Gaffer's idea): a
// node output's hash is built from its type, resolved parameters and input hashes before
// any pixel exists. FNV-1a over bytes, finalised with a 64-bit mix (splitmix64) so that
// nearby inputs do not give nearby hashes. Not cryptographic; collisions are negligible
// for cache keys.

#include <cstdint>
#include <cstring>
#include <string_view>
#include <type_traits>

namespace inkpass {

class Hasher {
 public:
  Hasher& bytes(const void* data, size_t size) {
    auto* p = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < size; ++i) {
      state_ ^= p[i];
      state_ *= 0x100000001b3ull;
    }
    return *this;
  }
  Hasher& text(std::string_view s) {
    value(uint64_t(s.size()));  // length first: ("ab","c") and ("a","bc") differ
    return bytes(s.data(), s.size());
  }
  template <typename T>
  requires std::is_arithmetic_v<T> Hasher& value(T v) { return bytes(&v, sizeof v); }
  uint64_t digest() const {
    uint64_t z = state_ + 0x9e3779b97f4a7c15ull;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
  }

 private:
  uint64_t state_ = 0xcbf29ce484222325ull;
};

}  // namespace inkpass
