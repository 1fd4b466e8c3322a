// Toroidal anti-aliased coverage of capsule strokes (see raster.h for the coverage formula).
// The scan runs along the stroke's major axis and, per column, covers only the minor-axis
// range the capsule can reach, so the work is proportional to the stroke's area, not to its
// bounding box (Praun 2001 §4.2: fitness is evaluated over the stroke's footprint only).

#include "tam/raster.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace inkpass::tam {
namespace {

int wrap(int v, int n) {
  const int r = v % n;
  return r < 0 ? r + n : r;
}

// Sorts by offset and keeps the largest coverage of each texel (a stroke that wraps onto
// itself covers those texels with its nearest copy).
void merge_duplicates(Footprint& fp) {
  std::vector<std::uint32_t> order(fp.size());
  std::iota(order.begin(), order.end(), 0u);
  std::sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) {
    return fp.offset[a] != fp.offset[b] ? fp.offset[a] < fp.offset[b] : a < b;
  });
  Footprint merged;
  merged.offset.reserve(fp.size());
  merged.coverage.reserve(fp.size());
  for (std::uint32_t k : order) {
    if (!merged.offset.empty() && merged.offset.back() == fp.offset[k]) {
      merged.coverage.back() = std::max(merged.coverage.back(), fp.coverage[k]);
    } else {
      merged.offset.push_back(fp.offset[k]);
      merged.coverage.push_back(fp.coverage[k]);
    }
  }
  fp = std::move(merged);
}

}  // namespace

void rasterize(const StrokeShape& shape, int size, std::ptrdiff_t stride, Footprint& out) {
  out.clear();
  const double n = size;
  const double hw = shape.half_width_px;
  const double reach = hw + 0.5;  // texel centres farther than this get no coverage
  const double len = shape.length * n;
  const bool major_x = std::abs(shape.dir_x) >= std::abs(shape.dir_y);
  // (u, v): the major and minor axes; the segment runs from a along +u.
  double du = major_x ? shape.dir_x : shape.dir_y;
  double dv = major_x ? shape.dir_y : shape.dir_x;
  double au = (major_x ? shape.x : shape.y) * n - 0.5 * len * du;
  double av = (major_x ? shape.y : shape.x) * n - 0.5 * len * dv;
  if (du < 0) {
    au += len * du;
    av += len * dv;
    du = -du;
    dv = -dv;
  }
  const double bu = au + len * du, bv = av + len * dv;
  const int u0 = int(std::ceil(au - reach - 0.5)), u1 = int(std::floor(bu + reach - 0.5));
  const int v_lo_all = int(std::ceil(std::min(av, bv) - reach - 0.5));
  const int v_hi_all = int(std::floor(std::max(av, bv) + reach - 0.5));
  const bool self_overlap = (u1 - u0 + 1) > size || (v_hi_all - v_lo_all + 1) > size;

  for (int i = u0; i <= u1; ++i) {
    const double uc = i + 0.5;
    // The part of the segment within `reach` of this column, and the minor range it spans.
    double t_lo = 0, t_hi = len;
    if (len > 0) {
      t_lo = std::clamp((uc - reach - au) / du, 0.0, len);
      t_hi = std::clamp((uc + reach - au) / du, 0.0, len);
    }
    const double va = av + t_lo * dv, vb = av + t_hi * dv;
    const int j0 = int(std::ceil(std::min(va, vb) - reach - 0.5));
    const int j1 = int(std::floor(std::max(va, vb) + reach - 0.5));
    const int wi = wrap(i, size);
    for (int j = j0; j <= j1; ++j) {
      const double vc = j + 0.5;
      const double t = std::clamp((uc - au) * du + (vc - av) * dv, 0.0, len);
      const double d = std::hypot(au + t * du - uc, av + t * dv - vc);
      const double coverage = std::min(d + 0.5, hw) - std::max(d - 0.5, -hw);
      if (coverage <= 0) continue;
      const int wj = wrap(j, size);
      const int x = major_x ? wi : wj, y = major_x ? wj : wi;
      out.offset.push_back(std::int32_t(std::ptrdiff_t(y) * stride + x));
      out.coverage.push_back(float(std::min(coverage, 1.0)));
    }
  }
  if (self_overlap) merge_duplicates(out);
}

void composite(const Footprint& footprint, Plane& image) {
  float* base = image.data();
  for (size_t k = 0; k < footprint.size(); ++k)
    base[footprint.offset[k]] *= 1.0f - footprint.coverage[k];
}

Plane render_stroke(const StrokeShape& shape, int size) {
  Plane plane(size, size);
  plane.fill(1.0f);
  Footprint fp;
  rasterize(shape, size, plane.stride(), fp);
  composite(fp, plane);
  return plane;
}

}  // namespace inkpass::tam
