#pragma once
// The generator's random numbers: PCG32 (O'Neill 2014, "PCG: a family of simple fast
// space-efficient statistically good algorithms"), with our own conversions to floats and
// ranges, because std::uniform_*_distribution differ between standard libraries and a TAM
// must be bit-identical for a seed on every platform.

#include <cstdint>

namespace inkpass::tam {

class Pcg32 {
 public:
  explicit Pcg32(std::uint64_t seed, std::uint64_t stream = 0x5851f42d4c957f2dull)
      : inc_((stream << 1u) | 1u) {
    next();
    state_ += seed;
    next();
  }

  std::uint32_t next() {
    const std::uint64_t old = state_;
    state_ = old * 6364136223846793005ull + inc_;
    const auto xorshifted = std::uint32_t(((old >> 18u) ^ old) >> 27u);
    const auto rot = std::uint32_t(old >> 59u);
    return (xorshifted >> rot) | (xorshifted << ((32u - rot) & 31u));
  }

  // Uniform in [0, 1), 53 random bits.
  double uniform() {
    const std::uint64_t hi = next(), lo = next();
    return double(((hi << 32u) | lo) >> 11u) * 0x1.0p-53;
  }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }

  // Uniform in [0, n) for n >= 1, without modulo bias (Lemire's multiply-and-reject).
  std::uint32_t below(std::uint32_t n) {
    std::uint64_t m = std::uint64_t(next()) * n;
    auto low = std::uint32_t(m);
    if (low < n) {
      const std::uint32_t threshold = (0u - n) % n;
      while (low < threshold) {
        m = std::uint64_t(next()) * n;
        low = std::uint32_t(m);
      }
    }
    return std::uint32_t(m >> 32u);
  }

 private:
  std::uint64_t state_ = 0;
  std::uint64_t inc_;
};

}  // namespace inkpass::tam
