// The stroke rasteriser (constant pixel width, ink conserved across the torus edges) and the
// multi-jittered candidate pool (one point per cell and per 1D stratum).

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <set>

#include "tam/metrics.h"
#include "tam/pool.h"
#include "tam/raster.h"

namespace inkpass::tam {
namespace {

double ink(const Plane& p) {
  return mean_darkness(p) * p.width() * p.height();
}

TEST(TamRaster, CrossSectionIsTheWidthAtEverySize) {
  for (const double width : {0.7, 1.0, 1.5, 2.5}) {
    for (const int n : {16, 64, 256}) {
      StrokeShape s;
      s.x = 0.5;
      s.y = 0.37 + 0.13 / n;  // off the texel grid
      s.length = 0.5;
      s.half_width_px = width / 2;
      const Plane p = render_stroke(s, n);
      double column = 0;
      for (int y = 0; y < n; ++y) column += 1.0 - p.at(n / 2, y);
      EXPECT_NEAR(column, width, 1e-5) << "width " << width << " size " << n;
      // Area: the segment's rectangle plus round caps no wider than the filter's reach.
      const double reach = width / 2 + 0.5;
      EXPECT_GT(ink(p), width * 0.5 * n);
      EXPECT_LT(ink(p), width * 0.5 * n + std::numbers::pi * reach * reach);
    }
  }
}

TEST(TamRaster, StrokesWrapAroundTheTorus) {
  const int n = 64;
  StrokeShape centred;
  centred.x = 0.5;
  centred.y = 0.5;
  centred.dir_x = std::cos(0.3);
  centred.dir_y = std::sin(0.3);
  centred.length = 0.4;
  centred.half_width_px = 0.75;
  // The same stroke moved by whole texels so that it crosses both seams.
  StrokeShape at_corner = centred;
  at_corner.x = 0.5 + 30.0 / n;
  at_corner.y = 0.5 + 31.0 / n;
  const Plane a = render_stroke(centred, n), b = render_stroke(at_corner, n);
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x)
      ASSERT_NEAR(b.at((x + 30) % n, (y + 31) % n), a.at(x, y), 1e-5) << x << "," << y;
  EXPECT_NEAR(ink(a), ink(b), 1e-3);  // nothing is clipped at the edges
  // Ink on both sides of both seams.
  double left = 0, right = 0, top = 0, bottom = 0;
  for (int k = 0; k < n; ++k) {
    left += 1 - b.at(0, k);
    right += 1 - b.at(n - 1, k);
    top += 1 - b.at(k, 0);
    bottom += 1 - b.at(k, n - 1);
  }
  EXPECT_GT(left, 0.5);
  EXPECT_GT(right, 0.5);
  EXPECT_GT(top, 0.5);
  EXPECT_GT(bottom, 0.5);
}

TEST(TamRaster, FullWidthLineCoversItsRowOnce) {
  const int n = 32;
  StrokeShape s;
  s.x = 0.3;
  s.y = 0.5 + 0.5 / n;  // centred on row 16
  s.length = 1.0;
  s.half_width_px = 0.5;
  const Plane p = render_stroke(s, n);
  for (int x = 0; x < n; ++x) EXPECT_NEAR(p.at(x, 16), 0.0f, 1e-6) << x;  // no double ink
  EXPECT_NEAR(ink(p), n, 1e-4);
}

TEST(TamPool, MultiJitteredPointsFillEveryStratum) {
  Pcg32 rng(5);
  const int m = 8, k = 8, count = m * k;
  const auto pts = multi_jittered(count, rng);
  ASSERT_EQ(int(pts.size()), count);
  std::set<int> cells, columns, rows;
  for (const auto& p : pts) {
    ASSERT_GE(p[0], 0.0);
    ASSERT_LT(p[0], 1.0);
    ASSERT_GE(p[1], 0.0);
    ASSERT_LT(p[1], 1.0);
    cells.insert(int(p[0] * m) + m * int(p[1] * k));
    columns.insert(int(p[0] * count));
    rows.insert(int(p[1] * count));
  }
  EXPECT_EQ(int(cells.size()), count);
  EXPECT_EQ(int(columns.size()), count);
  EXPECT_EQ(int(rows.size()), count);
  // Uniform points almost never do that.
  const auto uniform = uniform_points(count, rng);
  std::set<int> uniform_rows;
  for (const auto& p : uniform) uniform_rows.insert(int(p[1] * count));
  EXPECT_LT(int(uniform_rows.size()), count);
  // Counts that are not a square: the first `count` of a larger pattern.
  EXPECT_EQ(multi_jittered(50, rng).size(), 50u);
  EXPECT_EQ(multi_jittered(1, rng).size(), 1u);
}

}  // namespace
}  // namespace inkpass::tam
