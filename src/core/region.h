#pragma once
// A half-open pixel rectangle [x0, x1) x [y0, y1), as OIIO's ROI and Imath's Box2i
// (inclusive there) describe data and display windows.

#include <algorithm>
#include <cstdint>

namespace inkpass {

struct Region {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;

  static constexpr Region of_size(int width, int height) { return {0, 0, width, height}; }
  constexpr int width() const { return x1 - x0; }
  constexpr int height() const { return y1 - y0; }
  constexpr bool empty() const { return x1 <= x0 || y1 <= y0; }
  constexpr int64_t pixel_count() const { return empty() ? 0 : int64_t(width()) * height(); }
  constexpr bool contains(int x, int y) const { return x >= x0 && x < x1 && y >= y0 && y < y1; }
  // Every pixel of `o` lies in this region (an empty `o` lies in any).
  constexpr bool contains(const Region& o) const {
    return o.empty() || (x0 <= o.x0 && y0 <= o.y0 && x1 >= o.x1 && y1 >= o.y1);
  }
  // The bounding box of both (an empty one adds nothing).
  constexpr Region bounding(const Region& o) const {
    if (empty()) return o;
    if (o.empty()) return *this;
    return {std::min(x0, o.x0), std::min(y0, o.y0), std::max(x1, o.x1), std::max(y1, o.y1)};
  }
  constexpr Region intersect(const Region& o) const {
    Region r{std::max(x0, o.x0), std::max(y0, o.y0), std::min(x1, o.x1), std::min(y1, o.y1)};
    return r.empty() ? Region{} : r;
  }
  constexpr bool operator==(const Region&) const = default;
};

}  // namespace inkpass
