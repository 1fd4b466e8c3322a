// Candidate positions (pool.h): multi-jittered (Chiu, Shirley & Wang 1994) or uniform.

#include "tam/pool.h"

#include <cmath>
#include <utility>

namespace inkpass::tam {

std::vector<std::array<double, 2>> multi_jittered(int count, Pcg32& rng) {
  const int m = std::max(1, int(std::sqrt(double(count))));
  const int k = (count + m - 1) / m;  // m columns by k rows, m*k >= count
  const auto at = [m](int column, int row) { return size_t(row) * size_t(m) + size_t(column); };
  std::vector<double> xs(size_t(m) * size_t(k)), ys(xs.size());
  // The canonical arrangement: cell (i, j) holds the point whose x is in column stratum
  // j of column i and whose y is in row stratum i of row j.
  for (int j = 0; j < k; ++j)
    for (int i = 0; i < m; ++i) {
      xs[at(i, j)] = (i + (j + rng.uniform()) / k) / m;
      ys[at(i, j)] = (j + (i + rng.uniform()) / m) / k;
    }
  // Shuffling x within each grid column and y within each grid row keeps every cell and
  // every 1D stratum holding one point, and removes the canonical correlation.
  for (int i = 0; i < m; ++i)
    for (int j = 0; j + 1 < k; ++j)
      std::swap(xs[at(i, j)], xs[at(i, j + int(rng.below(std::uint32_t(k - j))))]);
  for (int j = 0; j < k; ++j)
    for (int i = 0; i + 1 < m; ++i)
      std::swap(ys[at(i, j)], ys[at(i + int(rng.below(std::uint32_t(m - i))), j)]);
  std::vector<std::array<double, 2>> points(xs.size());
  for (size_t i = 0; i < xs.size(); ++i) points[i] = {xs[i], ys[i]};
  for (size_t i = 0; i + 1 < points.size(); ++i)
    std::swap(points[i], points[i + rng.below(std::uint32_t(points.size() - i))]);
  points.resize(size_t(count));
  return points;
}

std::vector<std::array<double, 2>> uniform_points(int count, Pcg32& rng) {
  std::vector<std::array<double, 2>> points(static_cast<size_t>(count));
  for (auto& p : points) {
    p[0] = rng.uniform();
    p[1] = rng.uniform();
  }
  return points;
}

}  // namespace inkpass::tam
