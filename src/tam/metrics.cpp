// TAM measurements (metrics.h). Local tone on the torus: a separable box filter with
// wrap-around sums; the standard deviation over all window centres (docs/tam.md, uniformity).

#include "tam/metrics.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

namespace inkpass::tam {

double mean_darkness(const Plane& image) {
  double sum = 0;
  for (int y = 0; y < image.height(); ++y) {
    const float* row = image.row(y);
    double row_sum = 0;
    for (int x = 0; x < image.width(); ++x) row_sum += row[x];
    sum += row_sum;
  }
  return 1.0 - sum / (double(image.width()) * image.height());
}

double stroke_spacing_px(const TamParams& params, double tone) {
  tone = std::max(tone, 1e-3);
  if (params.style == StrokeStyle::stipple) {
    const double r = 0.5 * (params.radius_min_px + params.radius_max_px);
    return std::sqrt(std::numbers::pi * r * r / tone);
  }
  return params.width_px / tone;
}

double local_tone_std(const Plane& image, int box_px) {
  const int w = image.width(), h = image.height();
  const int box = std::max(1, std::min(box_px | 1, (std::min(w, h) - 1) | 1));
  const int r = box / 2;
  // Horizontal window sums with wrap, then vertical; values are darkness (1 - pixel).
  std::vector<double> horizontal(size_t(w) * size_t(h));
  for (int y = 0; y < h; ++y) {
    const float* row = image.row(y);
    double sum = 0;
    for (int k = -r; k <= r; ++k) sum += 1.0 - row[((k % w) + w) % w];
    for (int x = 0; x < w; ++x) {
      horizontal[size_t(y) * size_t(w) + size_t(x)] = sum;
      sum += (1.0 - row[(x + r + 1) % w]) - (1.0 - row[((x - r) % w + w) % w]);
    }
  }
  const double inv = 1.0 / (double(box) * box);
  double total = 0, total_sq = 0;
  for (int x = 0; x < w; ++x) {
    double sum = 0;
    for (int k = -r; k <= r; ++k)
      sum += horizontal[size_t(((k % h) + h) % h) * size_t(w) + size_t(x)];
    for (int y = 0; y < h; ++y) {
      const double local = sum * inv;
      total += local;
      total_sq += local * local;
      sum += horizontal[size_t((y + r + 1) % h) * size_t(w) + size_t(x)] -
             horizontal[size_t(((y - r) % h + h) % h) * size_t(w) + size_t(x)];
    }
  }
  const double count = double(w) * h;
  const double mean = total / count;
  return std::sqrt(std::max(0.0, total_sq / count - mean * mean));
}

int uniformity_box_px(const Tam& tam, int tone, int level) {
  const double spacing =
      stroke_spacing_px(tam.params, tam.measured_tone[size_t(tone)][size_t(level)]);
  return std::max(3, int(std::lround(spacing)) | 1);
}

double uniformity(const Tam& tam, int tone, int level) {
  return local_tone_std(tam.images[size_t(tone)][size_t(level)],
                        uniformity_box_px(tam, tone, level));
}

Plane contact_sheet(const Tam& tam, int tiles, int gap_px) {
  tiles = std::max(tiles, 1);
  gap_px = std::max(gap_px, 0);
  const int cell = tam.size(tam.levels() - 1) * tiles;
  int height = gap_px;
  for (int l = 0; l < tam.levels(); ++l) height += tam.size(l) * tiles + gap_px;
  const int width = gap_px + tam.tones() * (cell + gap_px);
  Plane sheet(width, height);
  sheet.fill(0.6f);
  int y0 = gap_px;
  for (int l = 0; l < tam.levels(); ++l) {
    const int n = tam.size(l);
    for (int t = 0; t < tam.tones(); ++t) {
      const Plane& image = tam.images[size_t(t)][size_t(l)];
      const int x0 = gap_px + t * (cell + gap_px);
      for (int y = 0; y < n * tiles; ++y)
        for (int x = 0; x < n * tiles; ++x) sheet.at(x0 + x, y0 + y) = image.at(x % n, y % n);
    }
    y0 += n * tiles + gap_px;
  }
  return sheet;
}

}  // namespace inkpass::tam
