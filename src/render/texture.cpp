#include <cmath>
#include <cstddef>

#include "render/scene.h"

namespace inkpass::render {
namespace {

// One axis of a wrapped bilinear lookup over `size` texels with centres at (i + 0.5) / size:
// the two texels either side of `coord` and the weight of the second.
struct Tap {
  int first = 0;
  int second = 0;
  float weight = 0;
};

Tap wrapped_tap(double coord, int size) {
  // The fraction first, in double: it keeps huge coordinates in range (their fraction is 0)
  // and the result is in [0, 1], 1 only when a tiny negative rounds up.
  const double fraction = coord - std::floor(coord);
  const double texel = fraction * size - 0.5;  // in [-0.5, size - 0.5]
  const double below = std::floor(texel);
  Tap tap;
  tap.first = int(below);
  if (tap.first < 0) tap.first += size;
  tap.second = tap.first + 1 == size ? 0 : tap.first + 1;
  tap.weight = float(texel - below);
  return tap;
}

}  // namespace

Vec3 Texture::sample_rgb(Vec2 uv) const {
  if (width <= 0 || height <= 0 || rgba.size() < size_t(width) * size_t(height) * 4) {
    return {1, 1, 1};
  }
  if (!std::isfinite(uv.x) || !std::isfinite(uv.y)) return {rgba[0], rgba[1], rgba[2]};
  const Tap x = wrapped_tap(uv.x, width);
  // Rows are stored top-down and v = 0 is the bottom row.
  const Tap y = wrapped_tap(1.0 - double(uv.y), height);
  auto texel = [&](int column, int row) {
    const float* p = &rgba[(size_t(row) * size_t(width) + size_t(column)) * 4];
    return Vec3{p[0], p[1], p[2]};
  };
  const Vec3 top = texel(x.first, y.first) * (1 - x.weight) + texel(x.second, y.first) * x.weight;
  const Vec3 bottom =
      texel(x.first, y.second) * (1 - x.weight) + texel(x.second, y.second) * x.weight;
  return top * (1 - y.weight) + bottom * y.weight;
}

}  // namespace inkpass::render
