// Outline: ink lines from the AOVs (method.md §4; Decaudin 1996, Saito & Takahashi 1990).
// Sources, each used when linked: depth (second difference of 1/Z over 1/Z, zero on planes
// at any angle, or the paper's plain Sobel on Z), normal (crease where 1 - n.n' exceeds
// 1 - cos(crease angle)), colour (the paper's Sobel on colour), object ID (neighbours
// differ) and the renderer's inverted-hull mask (coverage, used as it is). Edges are one
// pixel thin; depth and crease edges are linked by hysteresis (Canny 1986: a weak edge,
// above `hysteresis` times the threshold, joins when 8-connected to a strong one of its
// source within `hysteresis_px` steps, a bounded reach so a region equals its crop of the
// frame); width comes from an anti-aliased splat (outline_kernels.h), optionally scaled by
// depth and capped at `thin_parts` times the thickness of the surface under the line (its
// thinnest cross-section without a depth jump, as Pencil+ and Line Art taper lines on thin
// parts), down to 1 px; out = line colour * coverage, premultiplied.

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "nodes/outline.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep
#include <hwy/highway.h>

#include "nodes/outline_kernels.h"

HWY_BEFORE_NAMESPACE();
namespace inkpass::nodes::HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;
using D = hn::ScalableTag<float>;

// 1/Z, 0 for the background (Z >= 1e9) and for Z <= 0, into `out` (one padded row).
void InverseDepthRow(const float* z, float* out, int width) {
  const D d;
  for (int x = 0; x < width; x += int(hn::Lanes(d))) {
    const auto v = hn::Load(d, z + x);
    const auto hit =
        hn::And(hn::Gt(v, hn::Zero(d)), hn::Lt(v, hn::Set(d, kernels::kBackgroundDepth)));
    hn::Store(hn::IfThenElseZero(
                  hit, hn::Div(hn::Set(d, 1.0f), hn::IfThenElse(hit, v, hn::Set(d, 1.0f)))),
              d, out + x);
  }
}

// kernels::depth_edges_row over inverse-depth rows: `w` has one readable float before x = 0
// and after the row (the caller pads), `above`/`below` are null at the image's first/last row.
void DepthEdgesRow(const float* above, const float* w, const float* below, int width,
                   float threshold, float* mask, float weak_threshold, float* weak_mask) {
  const D d;
  const auto zero = hn::Zero(d);
  const auto two = hn::Set(d, 2.0f);
  const auto limit = hn::Set(d, threshold), weak_limit = hn::Set(d, weak_threshold);
  for (int x = 0; x < width; x += int(hn::Lanes(d))) {
    const auto c = hn::Load(d, w + x);
    const auto twice = hn::Mul(two, c);
    auto strength =
        hn::Neg(hn::Add(hn::Sub(hn::LoadU(d, w + x - 1), twice), hn::LoadU(d, w + x + 1)));
    if (above && below)
      strength =
          hn::Max(strength,
                  hn::Neg(hn::Add(hn::Sub(hn::Load(d, above + x), twice), hn::Load(d, below + x))));
    const auto hit = hn::Gt(c, zero);
    const auto relative = hn::Div(strength, hn::IfThenElse(hit, c, hn::Set(d, 1.0f)));
    hn::Store(hn::IfThenElseZero(hn::And(hit, hn::Gt(relative, limit)), hn::Set(d, 1.0f)), d,
              mask + x);
    if (weak_mask)
      hn::Store(hn::IfThenElseZero(hn::And(hit, hn::Gt(relative, weak_limit)), hn::Set(d, 1.0f)), d,
                weak_mask + x);
  }
}

// kernels::normal_edges_row: crease where 1 - n.n' > crease against the right neighbour and
// the row below (null at the last row). Only whole vectors whose right neighbours lie inside
// the row (a row may have no padding); returns where it stopped, for the caller's scalar tail.
int NormalEdgesRow(const float* nx, const float* ny, const float* nz, const float* bx,
                   const float* by, const float* bz, int width, float crease, float* mask,
                   float weak_crease, float* weak_mask) {
  const D d;
  const auto quarter = hn::Set(d, 0.25f);
  const auto one = hn::Set(d, 1.0f);
  const auto limit = hn::Set(d, crease), weak_limit = hn::Set(d, weak_crease);
  int x = 0;
  for (; x + int(hn::Lanes(d)) < width; x += int(hn::Lanes(d))) {
    const auto x0 = hn::Load(d, nx + x), y0 = hn::Load(d, ny + x), z0 = hn::Load(d, nz + x);
    auto length = [&](auto a, auto b, auto c) {
      return hn::Add(hn::Add(hn::Mul(a, a), hn::Mul(b, b)), hn::Mul(c, c));
    };
    auto dot = [&](auto a, auto b, auto c) {
      return hn::Add(hn::Add(hn::Mul(x0, a), hn::Mul(y0, b)), hn::Mul(z0, c));
    };
    const auto foreground = hn::Gt(length(x0, y0, z0), quarter);
    const auto x1 = hn::LoadU(d, nx + x + 1), y1 = hn::LoadU(d, ny + x + 1),
               z1 = hn::LoadU(d, nz + x + 1);
    // 1 - n.n' against the right neighbour and the one below, where that one is foreground.
    const auto right = hn::Sub(one, dot(x1, y1, z1));
    const auto right_ok = hn::And(foreground, hn::Gt(length(x1, y1, z1), quarter));
    auto edge = hn::And(right_ok, hn::Gt(right, limit));
    auto weak = hn::And(right_ok, hn::Gt(right, weak_limit));
    if (bx) {
      const auto x2 = hn::Load(d, bx + x), y2 = hn::Load(d, by + x), z2 = hn::Load(d, bz + x);
      const auto down = hn::Sub(one, dot(x2, y2, z2));
      const auto down_ok = hn::And(foreground, hn::Gt(length(x2, y2, z2), quarter));
      edge = hn::Or(edge, hn::And(down_ok, hn::Gt(down, limit)));
      weak = hn::Or(weak, hn::And(down_ok, hn::Gt(down, weak_limit)));
    }
    hn::Store(hn::IfThenElseZero(edge, one), d, mask + x);
    if (weak_mask) hn::Store(hn::IfThenElseZero(weak, one), d, weak_mask + x);
  }
  return x;
}

// kernels::sobel_edges_row over three rows with their borders replicated one float beyond
// each end (the caller pads): 1 where sqrt(gx^2 + gy^2) > threshold.
void SobelEdgesRow(const float* a, const float* m, const float* b, int width, float threshold,
                   float* mask) {
  const D d;
  const auto two = hn::Set(d, 2.0f);
  const auto limit = hn::Set(d, threshold);
  for (int x = 0; x < width; x += int(hn::Lanes(d))) {
    auto column = [&](int offset) {
      return hn::Add(
          hn::Add(hn::LoadU(d, a + x + offset), hn::Mul(two, hn::LoadU(d, m + x + offset))),
          hn::LoadU(d, b + x + offset));
    };
    auto row = [&](const float* r) {
      return hn::Add(hn::Add(hn::LoadU(d, r + x - 1), hn::Mul(two, hn::Load(d, r + x))),
                     hn::LoadU(d, r + x + 1));
    };
    const auto gx = hn::Sub(column(1), column(-1));
    const auto gy = hn::Sub(row(b), row(a));
    const auto magnitude = hn::Sqrt(hn::Add(hn::Mul(gx, gx), hn::Mul(gy, gy)));
    hn::Store(hn::IfThenElseZero(hn::Gt(magnitude, limit), hn::Set(d, 1.0f)), d, mask + x);
  }
}

// kernels::id_edges_row: 1 where the right neighbour or the one below holds another ID.
// Whole vectors whose right neighbours lie inside the row; returns where it stopped.
int IdEdgesRow(const float* id, const float* below, int width, float* mask) {
  const D d;
  int x = 0;
  for (; x + int(hn::Lanes(d)) < width; x += int(hn::Lanes(d))) {
    const auto v = hn::Load(d, id + x);
    auto edge = hn::Ne(hn::LoadU(d, id + x + 1), v);
    if (below) edge = hn::Or(edge, hn::Ne(hn::Load(d, below + x), v));
    hn::Store(hn::IfThenElseZero(edge, hn::Set(d, 1.0f)), d, mask + x);
  }
  return x;
}

// kernels::splat_coverage as a gather: every output pixel takes the maximum over the taps
// (dx, dy) of clamp(reach(x + dx, y + dy) - |(dx, dy)|, 0, 1), where reach is w / 2 + 0.5 at
// an edge pixel and -1e30 elsewhere (rows padded with -1e30 on both sides). Only taps nearer
// than the largest reach can add anything (farther ones clamp to 0, and 0 is where coverage
// starts), so the caller passes only those: 9 of the 25 offsets for 2 px lines.
void SplatRow(const float* const* reach_rows, const kernels::SplatTap* taps, int tap_count,
              int width, float* out) {
  const D d;
  const auto zero = hn::Zero(d), one = hn::Set(d, 1.0f);
  for (int x = 0; x < width; x += int(hn::Lanes(d))) {
    auto coverage = zero;
    for (int t = 0; t < tap_count; ++t) {
      const float* row = reach_rows[taps[t].row];
      if (!row) continue;  // outside the image
      const auto c = hn::Sub(hn::LoadU(d, row + x + taps[t].dx), hn::Set(d, taps[t].distance));
      coverage = hn::Max(coverage, hn::Min(hn::Max(c, zero), one));
    }
    hn::Store(coverage, d, out + x);
  }
}

}  // namespace inkpass::nodes::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include "core/simd.h"
#include "nodes/node_support.h"

namespace inkpass::nodes {

namespace kernels {

namespace {

float clamped(const Plane& p, int x, int y) {
  return p.at(std::clamp(x, 0, p.width() - 1), std::clamp(y, 0, p.height() - 1));
}
float inverse_depth(const Plane& z, int x, int y) {
  float d = z.at(x, y);
  return d > 0 && d < kBackgroundDepth ? 1.0f / d : 0.0f;
}
}  // namespace

float sobel_magnitude(const Plane& p, int x, int y) {
  auto v = [&](int dx, int dy) { return clamped(p, x + dx, y + dy); };
  float gx = (v(1, -1) + 2 * v(1, 0) + v(1, 1)) - (v(-1, -1) + 2 * v(-1, 0) + v(-1, 1));
  float gy = (v(-1, 1) + 2 * v(0, 1) + v(1, 1)) - (v(-1, -1) + 2 * v(0, -1) + v(1, -1));
  return std::sqrt(gx * gx + gy * gy);
}

void color_edges_row(const std::vector<const Plane*>& channels, int y, float threshold,
                     float* mask) {
  const int w = channels.empty() ? 0 : channels[0]->width();
  const int h = channels.empty() ? 0 : channels[0]->height();
  // The largest Sobel gradient over the channels at (x, y), as (gx, gy); (0, 0) outside.
  auto gradient = [&](int x, int y_at) -> std::pair<float, float> {
    if (x < 0 || y_at < 0 || x >= w || y_at >= h) return {0.0f, 0.0f};
    float best = -1, bx = 0, by = 0;
    for (const Plane* p : channels) {
      auto v = [&](int dx, int dy) { return clamped(*p, x + dx, y_at + dy); };
      const float gx = (v(1, -1) + 2 * v(1, 0) + v(1, 1)) - (v(-1, -1) + 2 * v(-1, 0) + v(-1, 1));
      const float gy = (v(-1, 1) + 2 * v(0, 1) + v(1, 1)) - (v(-1, -1) + 2 * v(0, -1) + v(1, -1));
      const float m = gx * gx + gy * gy;
      if (m > best) best = m, bx = gx, by = gy;
    }
    return {bx, by};
  };
  auto magnitude = [&](int x, int y_at) {
    const auto [gx, gy] = gradient(x, y_at);
    return std::sqrt(gx * gx + gy * gy);
  };
  for (int x = 0; x < w; ++x) {
    const auto [gx, gy] = gradient(x, y);
    const float m = std::sqrt(gx * gx + gy * gy);
    if (!(m > threshold)) {
      mask[x] = 0.0f;
      continue;
    }
    // Across the edge, along the gradient's main axis: a maximum, and of two equal pixels
    // (a step between them) the first, so a step draws one pixel column.
    const bool across_x = std::fabs(gx) >= std::fabs(gy);
    const float before = across_x ? magnitude(x - 1, y) : magnitude(x, y - 1);
    const float after = across_x ? magnitude(x + 1, y) : magnitude(x, y + 1);
    mask[x] = m > before && m >= after ? 1.0f : 0.0f;
  }
}

float depth_edge_planar(const Plane& z, int x, int y) {
  const float w = inverse_depth(z, x, y);
  if (w <= 0) return 0;
  // Axis directions only: a diagonal neighbour is 1.4 px away and would thicken lines.
  static const int directions[2][2] = {{1, 0}, {0, 1}};

  float strength = 0;
  for (const auto& d : directions) {
    int xa = x - d[0], ya = y - d[1], xb = x + d[0], yb = y + d[1];
    if (xa < 0 || ya < 0 || xb < 0 || yb < 0 || xa >= z.width() || xb >= z.width() ||
        ya >= z.height() || yb >= z.height())
      continue;
    float second = inverse_depth(z, xa, ya) - 2 * w + inverse_depth(z, xb, yb);
    strength = std::max(strength, -second / w);
  }
  return strength;
}

float normal_edge(const Plane& nx, const Plane& ny, const Plane& nz, int x, int y) {
  auto normal = [&](int px, int py, float n[3]) {
    n[0] = nx.at(px, py), n[1] = ny.at(px, py), n[2] = nz.at(px, py);
    return n[0] * n[0] + n[1] * n[1] + n[2] * n[2] > 0.25f;
  };
  float n[3], q[3];
  if (!normal(x, y, n)) return 0;
  float edge = 0;
  for (auto [qx, qy] : {std::pair{x + 1, y}, std::pair{x, y + 1}}) {
    if (qx >= nx.width() || qy >= nx.height() || !normal(qx, qy, q)) continue;
    edge = std::max(edge, 1 - (n[0] * q[0] + n[1] * q[1] + n[2] * q[2]));
  }
  return edge;
}

HWY_EXPORT(InverseDepthRow);
HWY_EXPORT(DepthEdgesRow);
HWY_EXPORT(NormalEdgesRow);
HWY_EXPORT(SobelEdgesRow);
HWY_EXPORT(IdEdgesRow);
HWY_EXPORT(SplatRow);

float id_edge(const Plane& id, int x, int y) {
  const float v = id.at(x, y);
  return (x + 1 < id.width() && id.at(x + 1, y) != v) ||
                 (y + 1 < id.height() && id.at(x, y + 1) != v)
             ? 1.0f
             : 0.0f;
}

void id_edges_row_reference(const Plane& id, int y, float* mask) {
  for (int x = 0; x < id.width(); ++x) mask[x] = id_edge(id, x, y);
}

void id_edges_row_simd(const Plane& id, int y, float* mask) {
  const int w = id.width();
  const int done = HWY_DYNAMIC_DISPATCH(IdEdgesRow)(
      id.row(y), y + 1 < id.height() ? id.row(y + 1) : nullptr, w, mask);
  for (int x = done; x < w; ++x) mask[x] = id_edge(id, x, y);
}

void splat_coverage_simd(const Plane& mask, const Plane& width_px, int first_row,
                         float max_width_px, Plane& coverage, int y0, int y1) {
  const float max_reach = max_width_px / 2 + 0.5f;
  const int reach = int(std::ceil(max_reach));
  const int w = mask.width();
  // Each source row as "reach" values with a margin (at least `reach`, a whole vector) of
  // -1e30 on both sides, so the row kernel reads neighbours without bounds checks.
  const int margin = (reach + 15) & ~15;
  const int e0 = std::max(first_row, y0 - reach),
            e1 = std::min(first_row + mask.height(), y1 + reach);
  Plane rows(padded_width(w) + 2 * margin + 16, std::max(1, e1 - e0));
  for (int ey = e0; ey < e1; ++ey) {
    float* r = rows.row(ey - e0);
    std::fill_n(r, rows.width(), -1e30f);
    float* row = r + margin;
    for (int x = 0; x < w; ++x)
      row[x] = mask.at(x, ey - first_row) > 0 ? width_px.at(x, ey - first_row) / 2 + 0.5f : -1e30f;
  }
  // The taps nearer than the largest reach a pixel can have (the distance computed as the
  // reference computes it).
  std::vector<SplatTap> taps;
  for (int dy = -reach; dy <= reach; ++dy)
    for (int dx = -reach; dx <= reach; ++dx) {
      const float distance = std::sqrt(float(dx) * float(dx) + float(dy) * float(dy));
      if (distance < max_reach) taps.push_back({dy + reach, dx, distance});
    }
  std::vector<const float*> window(size_t(2 * reach + 1));
  for (int y = y0; y < y1; ++y) {
    for (int k = -reach; k <= reach; ++k) {
      const int ey = y + k;
      window[size_t(k + reach)] = ey >= e0 && ey < e1 ? rows.row(ey - e0) + margin : nullptr;
    }
    HWY_DYNAMIC_DISPATCH(SplatRow)
    (window.data(), taps.data(), int(taps.size()), w, coverage.row(y - y0));
  }
}

void sobel_edges_row_reference(const Plane& p, int y, float threshold, float* mask) {
  for (int x = 0; x < p.width(); ++x) mask[x] = sobel_magnitude(p, x, y) > threshold ? 1.0f : 0.0f;
}

void sobel_edges_row_simd(const Plane& p, int y, float threshold, float* mask) {
  const int w = p.width(), h = p.height();
  Plane rows(padded_width(w) + 32, 3);  // rows y-1, y, y+1 clamped, borders replicated
  float* r[3];
  for (int k = 0; k < 3; ++k) {
    r[k] = rows.row(k) + 16;
    const float* source = p.row(std::clamp(y - 1 + k, 0, h - 1));
    std::copy(source, source + w, r[k]);
    r[k][-1] = source[0];
    r[k][w] = source[w - 1];
  }
  HWY_DYNAMIC_DISPATCH(SobelEdgesRow)(r[0], r[1], r[2], w, threshold, mask);
}

namespace {
// Pixel x of a mask row (and of the weak mask, when there is one): 1 where `strength` is over
// the threshold.
void mark_edge(float strength, int x, float threshold, float* mask, float weak_threshold,
               float* weak_mask) {
  mask[x] = strength > threshold ? 1.0f : 0.0f;
  if (weak_mask) weak_mask[x] = strength > weak_threshold ? 1.0f : 0.0f;
}
}  // namespace

void depth_edges_row_reference(const Plane& z, int y, float threshold, float* mask,
                               float weak_threshold, float* weak_mask) {
  for (int x = 0; x < z.width(); ++x) {
    mark_edge(depth_edge_planar(z, x, y), x, threshold, mask, weak_threshold, weak_mask);
  }
}

void depth_edges_row_simd(const Plane& z, int y, float threshold, float* mask, float weak_threshold,
                          float* weak_mask) {
  const int w = z.width(), h = z.height();
  // Three inverse-depth rows, each with a padding vector in front so x - 1 is readable.
  Plane rows(padded_width(w) + 32, 3);  // aligned, zeroed; row k starts 16 floats in
  float* inverse[3];
  for (int k = 0; k < 3; ++k) {
    inverse[k] = rows.row(k) + 16;
    int row = y - 1 + k;
    if (row >= 0 && row < h) HWY_DYNAMIC_DISPATCH(InverseDepthRow)(z.row(row), inverse[k], w);
  }
  const bool vertical = y > 0 && y < h - 1;
  HWY_DYNAMIC_DISPATCH(DepthEdgesRow)
  (vertical ? inverse[0] : nullptr, inverse[1], vertical ? inverse[2] : nullptr, w, threshold, mask,
   weak_threshold, weak_mask);
  // The first and last pixels have one horizontal neighbour only: the reference's rule.
  for (const int x : {0, w - 1}) {
    mark_edge(depth_edge_planar(z, x, y), x, threshold, mask, weak_threshold, weak_mask);
  }
}

void normal_edges_row_reference(const Plane& nx, const Plane& ny, const Plane& nz, int y,
                                float crease, float* mask, float weak_crease, float* weak_mask) {
  for (int x = 0; x < nx.width(); ++x) {
    mark_edge(normal_edge(nx, ny, nz, x, y), x, crease, mask, weak_crease, weak_mask);
  }
}

void normal_edges_row_simd(const Plane& nx, const Plane& ny, const Plane& nz, int y, float crease,
                           float* mask, float weak_crease, float* weak_mask) {
  const int w = nx.width();
  const bool below = y + 1 < nx.height();
  const int done = HWY_DYNAMIC_DISPATCH(NormalEdgesRow)(
      nx.row(y), ny.row(y), nz.row(y), below ? nx.row(y + 1) : nullptr,
      below ? ny.row(y + 1) : nullptr, below ? nz.row(y + 1) : nullptr, w, crease, mask,
      weak_crease, weak_mask);
  for (int x = done; x < w; ++x) {
    mark_edge(normal_edge(nx, ny, nz, x, y), x, crease, mask, weak_crease, weak_mask);
  }
}

void splat_coverage(const Plane& mask, const Plane& width_px, int first_row, float max_width_px,
                    Plane& coverage, int y0, int y1) {
  const int reach = int(std::ceil(max_width_px / 2 + 0.5f));
  const int w = mask.width();
  for (int y = y0; y < y1; ++y) std::fill_n(coverage.row(y - y0), w, 0.0f);
  const int e0 = std::max(first_row, y0 - reach),
            e1 = std::min(first_row + mask.height(), y1 + reach);
  for (int ey = e0; ey < e1; ++ey) {
    const float* edges = mask.row(ey - first_row);
    for (int ex = 0; ex < w; ++ex) {
      if (edges[ex] <= 0) continue;
      const float half = width_px.at(ex, ey - first_row) / 2 + 0.5f;
      const int r = int(std::ceil(half));
      for (int y = std::max(y0, ey - r); y < std::min(y1, ey + r + 1); ++y) {
        float* out = coverage.row(y - y0);
        const float dy = float(y - ey);
        for (int x = std::max(0, ex - r); x < std::min(w, ex + r + 1); ++x) {
          const float dx = float(x - ex);
          const float c = std::clamp(half - std::sqrt(dx * dx + dy * dy), 0.0f, 1.0f);
          out[x] = std::max(out[x], c);
        }
      }
    }
  }
}

float surface_thickness(const Plane& z, int x, int y, int limit, float jump) {
  const auto hit = [](float depth) { return depth > 0 && depth < kBackgroundDepth; };
  if (!hit(z.at(x, y))) return 0.0f;
  const auto joined = [&](float a, float b) {
    return hit(b) && std::fabs(a - b) <= jump * std::min(a, b);
  };
  float thinnest = std::numeric_limits<float>::infinity();
  for (const auto& [dx, dy] : {std::pair{1, 0}, {0, 1}, {1, 1}, {1, -1}}) {
    const float step_length = dx != 0 && dy != 0 ? float(M_SQRT2) : 1.0f;
    int run = 1;
    for (int sign : {1, -1}) {
      int px = x, py = y;
      // A run as long as the thinnest so far cannot be the thinnest: stop there.
      for (int step = 0; step < limit && float(run) * step_length < thinnest; ++step) {
        const int nx = px + sign * dx, ny = py + sign * dy;
        if (nx < 0 || ny < 0 || nx >= z.width() || ny >= z.height()) {
          run += limit - step;  // the surface goes on beyond the frame
          break;
        }
        if (!joined(z.at(px, py), z.at(nx, ny))) break;
        px = nx, py = ny;
        ++run;
      }
    }
    thinnest = std::min(thinnest, float(run) * step_length);
  }
  return thinnest;
}

void link_weak_edges(Plane& strong, const Plane& weak, int steps) {
  const int w = strong.width(), h = strong.height();
  if (steps <= 0 || w == 0 || h == 0) return;
  // Breadth first from every strong pixel, through 8-connected weak ones: a pixel's distance
  // is its fewest steps to a strong one, so the set taken is the same in any visiting order.
  std::vector<uint8_t> distance(size_t(w) * size_t(h), 255);
  std::vector<int32_t> queue;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      if (strong.at(x, y) > 0) {
        distance[size_t(y) * size_t(w) + size_t(x)] = 0;
        queue.push_back(y * w + x);
      }
  for (size_t head = 0; head < queue.size(); ++head) {
    const int at = queue[head], x = at % w, y = at / w;
    const int next = distance[size_t(at)] + 1;
    if (next > steps) continue;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int nx = x + dx, ny = y + dy;
        if (nx < 0 || ny < 0 || nx >= w || ny >= h || !(weak.at(nx, ny) > 0)) continue;
        uint8_t& d = distance[size_t(ny) * size_t(w) + size_t(nx)];
        if (d <= next) continue;
        d = uint8_t(next);
        strong.at(nx, ny) = 1.0f;
        queue.push_back(ny * w + nx);
      }
  }
}

}  // namespace kernels

namespace {

enum Port { kDepth, kNormal, kColor, kId, kHull };

class OutlineNode : public graph::StencilNode {
 public:
  explicit OutlineNode(const Params& p)
      : planar_(p.string("depth_mode") == "planar"),
        depth_threshold_(float(p.number("depth_threshold"))),
        crease_(1.0f - float(std::cos(p.number("crease_angle_deg") * M_PI / 180.0))),
        weak_crease_(1.0f - float(std::cos(p.number("crease_angle_deg") * p.number("hysteresis") *
                                           M_PI / 180.0))),
        hysteresis_(float(p.number("hysteresis"))),
        hysteresis_px_(int(p.integer("hysteresis_px"))),
        color_threshold_(float(p.number("color_threshold"))),
        width_px_(float(p.number("width_px"))),
        reference_depth_(float(p.number("width_reference_depth"))),
        thin_parts_(float(p.number("thin_parts"))),
        color_(p.color("color")) {
    for (LineStyle& style : styles_) style = {width_px_, color_};
    hull_color_ = color_;
    parse_styles(p.json("styles"));
  }

  InferResult infer(const InferArgs& args) override {
    InferResult result;
    const ImageFormat* any = nullptr;
    for (size_t i = 0; i < args.inputs.size(); ++i) {
      linked_[i] = args.inputs[i].has_value();
      if (linked_[i] && !any) any = &*args.inputs[i];
    }
    if (!any) {
      result.problems.push_back(NodeProblem{"input-missing",
                                            "link at least one of depth, normal, color, id, hull",
                                            {},
                                            {},
                                            "depth and normal give silhouettes and creases"});
      return result;
    }
    if (!styles_problem_.empty())
      result.problems.push_back(
          NodeProblem{"param-range", styles_problem_, "styles", {}, styles_hint_});
    if (linked_[kColor]) {
      const ImageFormat& c = *args.inputs[kColor];
      color_channels_ = {c.channel_index("R"), c.channel_index("G"), c.channel_index("B")};
    }
    result.outputs.push_back(ImageFormat{any->width, any->height, {"R", "G", "B", "A"}});
    return result;
  }

  float max_width() const {
    float widest = 0;
    for (const LineStyle& style : styles_) widest = std::max(widest, style.width_px);
    return reference_depth_ > 0 ? widest * kMaxDepthScale : widest;
  }
  int linking() const { return hysteresis_ < 1.0f ? hysteresis_px_ : 0; }
  // How far a thin part's cross-section is followed each way: a surface at least
  // max_width / thin_parts thick caps no line.
  int thin_reach() const { return thin_parts_ > 0 ? int(std::ceil(max_width() / thin_parts_)) : 0; }
  // The splat's reach (an edge contributes only within reach - 1), plus 1 for the edge tests
  // (a colour edge compares its neighbours' Sobel, which reach 2 further), plus the
  // hysteresis's steps, plus the thin parts' cross-sections.
  int halo_px() const override {
    return int(std::ceil(max_width() / 2 + 0.5f)) + 1 + linking() + thin_reach();
  }

  // Works in the input window's coordinates (every input has the same window, RunArgs):
  // its edges are treated as the frame's, which they are or which lie beyond the halo.
  void run_rows(const RunArgs& args, int y0, int y1) const override {
    Image& out = *args.outputs[0];
    const Region window = any_input(args).data_window();
    const Region region = out.data_window();
    const int w = window.width(), h = window.height();
    const int ox = region.x0 - window.x0, oy = region.y0 - window.y0;
    y0 -= window.y0;  // local rows from here on
    y1 -= window.y0;
    const int reach = int(std::ceil(max_width() / 2 + 0.5f));
    const int e0 = std::max(0, y0 - reach), e1 = std::min(h, y1 + reach);
    // One-pixel edges (and their widths) for the rows [e0, e1) this strip's lines can come
    // from, and the strip's coverage: small planes, so no huge page is zeroed per strip
    // (full-height planes per strip cost 30-140 ms a 1080p frame in page clearing). With
    // hysteresis, depth and crease edges are found for `link` rows more each side, strong
    // and weak, and each source's weak edges within `link` steps of its strong ones join.
    const int link = linking();
    const int m0 = std::max(0, e0 - link), m1 = std::min(h, e1 + link);
    // Thin parts: how far a cross-section is followed, and the depth jump that ends it.
    const int thin_reach = this->thin_reach();
    const float thin_jump = planar_ && depth_threshold_ > 0 ? depth_threshold_ : 0.1f;
    // One mask per edge kind (rows [m0, m1)); the strip's layers are splatted from them.
    std::array<std::optional<Plane>, kKinds> masks;
    auto mask_of = [&](Kind kind) -> Plane& {
      auto& m = masks[size_t(kind)];
      if (!m) m.emplace(Plane::uninitialized(w, m1 - m0));  // each detector writes whole rows
      return *m;
    };
    const Plane* z = linked_[kDepth] ? &args.inputs[kDepth]->channels()[0].plane : nullptr;
    const bool simd = simd_enabled();
    Plane row_mask(w, 1);  // aligned, as the SIMD kernels store whole vectors
    // Each detector thresholds its measure once, or (weak_edges set) twice in one pass.
    auto depth_edges = [&](int y, float threshold, float* edges, float weak_threshold,
                           float* weak_edges) {
      if (planar_) {
        (simd ? kernels::depth_edges_row_simd : kernels::depth_edges_row_reference)(
            *z, y, threshold, edges, weak_threshold, weak_edges);
        return;
      }
      // The plain Sobel on Z, on object pixels only (the background's 1e10 is no depth).
      for (const auto& [limit, found] :
           {std::pair{threshold, edges}, {weak_threshold, weak_edges}}) {
        if (!found) continue;
        (simd ? kernels::sobel_edges_row_simd : kernels::sobel_edges_row_reference)(*z, y, limit,
                                                                                    found);
        for (int x = 0; x < w; ++x)
          if (z->at(x, y) >= kernels::kBackgroundDepth) found[x] = 0.0f;
      }
    };
    auto crease_edges = [&](int y, float crease, float* edges, float weak_crease,
                            float* weak_edges) {
      const auto& n = args.inputs[kNormal]->channels();
      (simd ? kernels::normal_edges_row_simd : kernels::normal_edges_row_reference)(
          n[0].plane, n[1].plane, n[2].plane, y, crease, edges, weak_crease, weak_edges);
    };
    // A thresholded source over rows [m0, m1), linked by hysteresis when it is on.
    auto add_linked = [&](Kind kind, auto&& detect, float threshold, float weak_threshold) {
      Plane& strong = mask_of(kind);
      if (link <= 0) {
        for (int y = m0; y < m1; ++y) detect(y, threshold, strong.row(y - m0), 0.0f, nullptr);
        return;
      }
      Plane weak = Plane::uninitialized(w, m1 - m0);
      for (int y = m0; y < m1; ++y)
        detect(y, threshold, strong.row(y - m0), weak_threshold, weak.row(y - m0));
      kernels::link_weak_edges(strong, weak, link);
    };
    if (z && depth_threshold_ > 0)
      add_linked(kSilhouette, depth_edges, depth_threshold_, depth_threshold_ * hysteresis_);
    if (linked_[kNormal] && crease_ > 0) add_linked(kCrease, crease_edges, crease_, weak_crease_);
    for (int y = e0; y < e1; ++y) {
      if (linked_[kColor] && color_threshold_ > 0) {
        std::vector<const Plane*> planes;
        for (int k : color_channels_)
          planes.push_back(&args.inputs[kColor]->channels()[size_t(k)].plane);
        kernels::color_edges_row(planes, y, color_threshold_, mask_of(kColorEdge).row(y - m0));
      }
      if (linked_[kId])
        (simd ? kernels::id_edges_row_simd : kernels::id_edges_row_reference)(
            args.inputs[kId]->channels()[0].plane, y, mask_of(kIdEdge).row(y - m0));
    }
    // Kinds of one colour are one layer: one splat of their edges, each edge pixel as wide as
    // the widest kind found there (scaled by depth). Layers are drawn over each other in kind
    // order, over the hull.
    struct Layer {
      std::array<float, 4> color;
      Plane coverage;
    };
    std::vector<Layer> layers;
    std::array<bool, kKinds> drawn{};
    for (int first = 0; first < kKinds; ++first) {
      if (drawn[size_t(first)] || !masks[size_t(first)]) continue;
      const std::array<float, 4>& colour = styles_[size_t(first)].color;
      Plane lines(w, e1 - e0), widths(w, e1 - e0);
      for (int kind = first; kind < kKinds; ++kind) {
        if (!masks[size_t(kind)] || styles_[size_t(kind)].color != colour) continue;
        drawn[size_t(kind)] = true;
        const Plane& m = *masks[size_t(kind)];
        const float width_px = styles_[size_t(kind)].width_px;
        for (int y = e0; y < e1; ++y) {  // branch-free, so the compiler vectorises it
          const float* edge = m.row(y - m0);
          float* line = lines.row(y - e0);
          float* width = widths.row(y - e0);
          for (int x = 0; x < w; ++x) {
            const bool on = edge[x] > 0;
            line[x] = on ? 1.0f : line[x];
            width[x] = on ? std::max(width[x], width_px) : width[x];
          }
        }
      }
      if (reference_depth_ > 0 && z)
        for (int y = e0; y < e1; ++y)
          for (int x = 0; x < w; ++x)
            if (z->at(x, y) > 0)
              widths.at(x, y - e0) *=
                  std::clamp(reference_depth_ / z->at(x, y), 1.0f / kMaxDepthScale, kMaxDepthScale);
      // A line no wider than thin_parts of the surface under it, and no thinner than 1 px.
      if (thin_parts_ > 0 && z) {
        for (int y = e0; y < e1; ++y)
          for (int x = 0; x < w; ++x) {
            float& width = widths.at(x, y - e0);
            if (!(lines.at(x, y - e0) > 0) || width <= kThinnestLinePx) continue;
            const float thickness = kernels::surface_thickness(*z, x, y, thin_reach, thin_jump);
            if (thickness > 0)
              width = std::min(width, std::max(kThinnestLinePx, thin_parts_ * thickness));
          }
      }
      Layer layer{colour, Plane::uninitialized(w, y1 - y0)};  // the splat writes every row
      (simd ? kernels::splat_coverage_simd : kernels::splat_coverage)(
          lines, widths, e0, max_width(), layer.coverage, y0, y1);
      layers.push_back(std::move(layer));
    }
    const Plane* hull = linked_[kHull] ? &args.inputs[kHull]->channels()[0].plane : nullptr;
    auto& channels = out.channels();
    const bool one_colour =
        layers.size() <= 1 && (layers.empty() || layers[0].color == hull_color_);
    const int rw = region.width();
    for (int y = y0; y < y1; ++y) {
      std::array<float*, 4> out_row;
      for (int k = 0; k < 4; ++k) out_row[size_t(k)] = channels[size_t(k)].plane.row(y - oy);
      if (one_colour) {
        // The lines and the hull as one coverage (their maximum), in one colour; premultiplied
        // (the colour is given unpremultiplied, as a user picks it). Branch-free per pixel.
        const std::array<float, 4>& colour = layers.empty() ? hull_color_ : layers[0].color;
        const float* line = layers.empty() ? nullptr : layers[0].coverage.row(y - y0) + ox;
        const float* hull_row = hull ? hull->row(y) + ox : nullptr;
        float* alpha = out_row[3];
        for (int x = 0; x < rw; ++x) {
          const float h_cover = hull_row ? std::clamp(hull_row[x], 0.0f, 1.0f) : 0.0f;
          float a = line ? line[x] : h_cover;
          if (hull_row) a = std::max(a, h_cover);
          alpha[x] = a * colour[3];
        }
        for (int k = 0; k < 3; ++k)
          for (int x = 0; x < rw; ++x) out_row[size_t(k)][x] = colour[size_t(k)] * alpha[x];
        continue;
      }
      for (int x = 0; x < rw; ++x) {
        const int lx = x + ox;
        const float h_cover = hull ? std::clamp(hull->at(lx, y), 0.0f, 1.0f) : 0.0f;
        std::array<float, 4> c{};  // premultiplied RGBA
        auto over = [&](const std::array<float, 4>& colour, float coverage) {
          const float a = coverage * colour[3];
          for (int k = 0; k < 3; ++k) c[size_t(k)] = colour[size_t(k)] * a + c[size_t(k)] * (1 - a);
          c[3] = a + c[3] * (1 - a);
        };
        if (hull) over(hull_color_, h_cover);
        for (const Layer& layer : layers) over(layer.color, layer.coverage.at(lx, y - y0));
        for (int k = 0; k < 4; ++k) out_row[size_t(k)][x] = c[size_t(k)];
      }
    }
  }

 private:
  static constexpr float kMaxDepthScale = 4.0f;
  static constexpr float kThinnestLinePx = 1.0f;

  // The edge kinds with a style of their own, in drawing order (the last on top).
  enum Kind { kCrease, kColorEdge, kIdEdge, kSilhouette, kKinds };
  static constexpr std::array<const char*, kKinds> kKindNames = {"crease", "color", "id",
                                                                 "silhouette"};
  struct LineStyle {
    float width_px;
    std::array<float, 4> color;
  };

  // `styles`: {"crease": {"width_px": 1, "color": [r, g, b(, a)]}, ..., "hull": {"color": ...}};
  // what is wrong is kept for infer() to report.
  void parse_styles(const Json& styles) {
    auto fail = [&](std::string message, std::string hint) {
      if (styles_problem_.empty())
        styles_problem_ = std::move(message), styles_hint_ = std::move(hint);
    };
    std::vector<std::string> kinds(kKindNames.begin(), kKindNames.end());
    kinds.push_back("hull");
    for (const auto& [kind, style] : styles.items()) {
      const auto known = std::find(kinds.begin(), kinds.end(), kind);
      if (known == kinds.end()) {
        const auto near = graph::did_you_mean(kind, kinds);
        fail("styles: no edge kind '" + kind + "'",
             near ? "did you mean '" + *near + "'?" : "kinds: crease, color, id, silhouette, hull");
        continue;
      }
      const bool is_hull = kind == "hull";
      if (!style.is_object()) {
        fail("styles." + kind + " is not an object",
             R"(write {"width_px": 2, "color": [0, 0, 0]})");
        continue;
      }
      for (const auto& [field, value] : style.items()) {
        if (field == "width_px" && !is_hull) {
          if (!value.is_number() || !(value.get<double>() >= 0.5 && value.get<double>() <= 64)) {
            fail("styles." + kind + ".width_px must be a number in [0.5, 64]", {});
            continue;
          }
          styles_[size_t(known - kinds.begin())].width_px = value.get<float>();
        } else if (field == "color") {
          const bool ok =
              value.is_array() && (value.size() == 3 || value.size() == 4) &&
              std::all_of(value.begin(), value.end(), [](const Json& v) {
                return v.is_number() && std::isfinite(v.get<double>()) && v.get<double>() >= 0;
              });
          if (!ok) {
            fail("styles." + kind + ".color must be [r, g, b] or [r, g, b, a] of numbers >= 0", {});
            continue;
          }
          std::array<float, 4> c = {value[0].get<float>(), value[1].get<float>(),
                                    value[2].get<float>(),
                                    value.size() == 4 ? value[3].get<float>() : 1.0f};
          if (is_hull)
            hull_color_ = c;
          else
            styles_[size_t(known - kinds.begin())].color = c;
        } else {
          fail("styles." + kind + ": no field '" + field + "'",
               is_hull ? "the hull takes a color (its width is the renderer's --hull-width)"
                       : "a style takes width_px and color");
        }
      }
    }
  }

  const Image& any_input(const RunArgs& args) const {
    for (const Image* in : args.inputs)
      if (in) return *in;
    throw std::logic_error("Outline runs with no input");  // infer() refuses that
  }

  bool planar_;
  float depth_threshold_, crease_, weak_crease_, hysteresis_;
  int hysteresis_px_;
  float color_threshold_, width_px_, reference_depth_, thin_parts_;
  std::array<float, 4> color_;
  std::array<LineStyle, kKinds> styles_;
  std::array<float, 4> hull_color_;
  std::string styles_problem_, styles_hint_;
  std::array<bool, 5> linked_{};
  std::vector<int> color_channels_;
};

}  // namespace

const NodeSpec& outline_spec() {
  static const NodeSpec spec{
      "Outline",
      "hand-drawn",
      "Ink lines (method.md 4): silhouettes from depth, creases from normals, optional edges from "
      "colour and object IDs, and the renderer's inverted-hull mask; each source is used when "
      "linked. "
      "Output: the line colour with anti-aliased coverage as alpha, to put Over the shading.",
      NodeKind::stencil,
      {InputSpec{"depth", "Camera depth Z (silhouettes).", true, 1, {}},
       InputSpec{"normal", "World normal X,Y,Z (creases).", true, 3, {}},
       InputSpec{"color",
                 "Colour for the paper's Sobel-on-colour edges (texture edges too).",
                 true,
                 0,
                 {"R", "G", "B"}},
       InputSpec{"id", "Object ID (edges between touching objects at equal depth).", true, 1, {}},
       InputSpec{"hull",
                 "The renderer's inverted-hull mask A (used as coverage, not widened).",
                 true,
                 1,
                 {}}},
      {OutputSpec{"image", "R,G,B,A: line colour times coverage, premultiplied."}},
      {ParamSpec{"depth_mode",
                 ParamType::choice,
                 "planar",
                 "planar: second difference of 1/Z over 1/Z, no false edges on surfaces at grazing "
                 "angles; "
                 "sobel: the plain Sobel magnitude of Z in scene units.",
                 0,
                 0,
                 {"planar", "sobel"}},
       ParamSpec{
           "depth_threshold",
           ParamType::number,
           0.1,
           "Depth edge threshold (planar: the relative depth jump, 0.1 = the far side 10% further; "
           "sobel: scene units); 0 turns depth off. Below about 0.03 planar fires inside the limb "
           "of "
           "curved objects, where 1/Z bends sharply.",

           0.0,
           1e9,
           {}},
       ParamSpec{"crease_angle_deg",
                 ParamType::number,
                 35.0,
                 "Normals further apart than this draw a crease; 0 turns creases off.",
                 0.0,
                 180.0,
                 {}},
       ParamSpec{"hysteresis",
                 ParamType::number,
                 0.5,
                 "Weak edges (depth and crease above this fraction of their threshold) join a line "
                 "when they connect to a strong one within hysteresis_px steps, so a bevel or a "
                 "rounded edge that flickers around the threshold draws one line, not dots; 1 "
                 "turns it off.",
                 0.05,
                 1.0,
                 {}},
       ParamSpec{"hysteresis_px",
                 ParamType::integer,
                 6,
                 "How far, in 8-connected pixel steps, a strong edge pulls in weak ones.",
                 0,
                 32,
                 {}},
       ParamSpec{"color_threshold",
                 ParamType::number,
                 0.5,
                 "Sobel magnitude of colour above which a texture edge is drawn; 0 turns it off.",
                 0.0,
                 1e6,
                 {}},
       ParamSpec{"width_px", ParamType::number, 2.0, "Line width in pixels.", 0.5, 64.0, {}},
       ParamSpec{
           "width_reference_depth",
           ParamType::number,
           0.0,
           "Depth at which lines are width_px wide; nearer lines get wider, further ones thinner "
           "(at most 4x either way). 0: the same width everywhere.",
           0.0,
           1e9,
           {}},
       ParamSpec{"thin_parts",
                 ParamType::number,
                 0.25,
                 "A line is at most this fraction of the thickness of the surface under it (its "
                 "thinnest cross-section without a depth jump), and never under 1 px, so legs "
                 "and rails are not swallowed by lines wider than they are; 0 turns it off. "
                 "Needs depth.",
                 0.0,
                 1.0,
                 {}},
       ParamSpec{
           "styles",
           ParamType::object,
           Json::object(),
           "Line styles per edge kind: {\"crease\": {\"width_px\": 1, \"color\": [r, g, b, a]}, "
           "...} for crease, color, id and silhouette (depth), and a color for hull; a kind "
           "not given uses width_px and color. Kinds of different colours are drawn "
           "crease, color, id, silhouette, each over the last, over the hull.",
           0,
           0,
           {}},
       ParamSpec{"color",
                 ParamType::color,
                 Json::array({0.0, 0.0, 0.0, 1.0}),
                 "Line colour, scene-linear [R, G, B, A] (A: line opacity). Black by default: "
                 "darker than any shading it is drawn over (docs/look.md).",
                 0.0,
                 1e6,
                 {}}},
      [](const NodeSetup& setup) { return std::make_unique<OutlineNode>(setup.params); }};
  return spec;
}

}  // namespace inkpass::nodes
#endif
