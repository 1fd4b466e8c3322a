// Yee 2004's perceptual test; the formulas are in perceptual.h.

#include "core/perceptual.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <numbers>
#include <vector>

#include "core/parallel.h"

namespace inkpass {
namespace {

constexpr int kLevels = 8;  // blur levels, as Yee's and idiff's pyramids

struct Matrix3 {
  float m[3][3];
};

// A linear RGB space: its matrix to XYZ and its white, XYZ of RGB (1, 1, 1): the matrix's
// row sums, added left to right in float as OIIO's literal sums are.
struct RgbSpace {
  Matrix3 to_xyz;
  float white[3];
  constexpr explicit RgbSpace(const Matrix3& m)
      : to_xyz(m),
        white{m.m[0][0] + m.m[0][1] + m.m[0][2], m.m[1][0] + m.m[1][1] + m.m[1][2],
              m.m[2][0] + m.m[2][1] + m.m[2][2]} {}
};

// CIELAB's a* and b* of an XYZ colour, against `white` (CIE 15, in float).
struct ChromaAB {
  float a, b;
};
ChromaAB lab_ab(const float xyz[3], const float white[3]) {
  const float epsilon = 216.0f / 24389.0f, kappa = 24389.0f / 27.0f;
  float f[3];
  for (int i = 0; i < 3; ++i) {
    const float r = xyz[i] / white[i];
    f[i] = r > epsilon ? std::pow(r, 1.0f / 3.0f) : (kappa * r + 16.0f) / 116.0f;
  }
  return {500.0f * (f[0] - f[1]), 200.0f * (f[1] - f[2])};
}

void to_xyz(const Matrix3& m, float r, float g, float b, float xyz[3]) {
  for (int i = 0; i < 3; ++i) xyz[i] = r * m.m[i][0] + g * m.m[i][1] + b * m.m[i][2];
}

// Barten's contrast sensitivity at a spatial frequency (cycles per degree) and an adapting
// luminance (cd/m²), as Yee uses it.
float contrast_sensitivity(float cycles_per_degree, float luminance) {
  const float a = 440.0f * std::pow(1.0f + 0.7f / luminance, -0.2f);
  const float b = 0.3f * std::pow(1.0f + 100.0f / luminance, 0.15f);
  return a * cycles_per_degree * std::exp(-b * cycles_per_degree) *
         std::sqrt(1.0f + 0.06f * std::exp(b * cycles_per_degree));
}

// Daly's visual masking: how much a contrast already present hides a difference.
float visual_masking(float contrast) {
  const float a = std::pow(392.498f * contrast, 0.7f);
  const float b = std::pow(0.0153f * a, 4.0f);
  return std::pow(1.0f + b, 0.25f);
}

// Ward Larson's threshold versus intensity: the smallest visible luminance difference
// (cd/m²) at an adapting luminance.
float threshold_vs_intensity(float adapt) {
  const float log_a = std::log10(adapt);
  float r;
  if (log_a < -3.94f)
    r = -2.86f;
  else if (log_a < -1.44f)
    r = std::pow(0.405f * log_a + 1.6f, 2.18f) - 2.86f;
  else if (log_a < -0.0184f)
    r = log_a - 0.395f;
  else if (log_a < 1.9f)
    r = std::pow(0.249f * log_a + 0.65f, 2.7f) - 0.72f;
  else
    r = log_a - 1.255f;
  return std::pow(10.0f, r);
}

// clamp() that sends NaN (0 times an infinite weight, at frequencies where the sensitivity
// underflows) to the low end, as Yee's factor does.
float clamp_factor(float v) {
  if (!(v >= 1.0f)) return 1.0f;
  return std::min(v, 10.0f);
}

// next = current blurred by [0.05 0.25 0.4 0.25 0.05] across and down, edges clamped.
void blur_level(const std::vector<float>& current, std::vector<float>& next, int width,
                int height) {
  constexpr float kKernel[5] = {0.05f, 0.25f, 0.4f, 0.25f, 0.05f};
  std::vector<float> across(current.size());
  parallel_rows(0, height, kDefaultRowsPerTask, [&](int y0, int y1) {
    for (int y = y0; y < y1; ++y) {
      const float* in = current.data() + size_t(y) * size_t(width);
      float* out = across.data() + size_t(y) * size_t(width);
      for (int x = 0; x < width; ++x) {
        float sum = 0;
        for (int k = -2; k <= 2; ++k) sum += kKernel[k + 2] * in[std::clamp(x + k, 0, width - 1)];
        out[x] = sum;
      }
    }
  });
  parallel_rows(0, height, kDefaultRowsPerTask, [&](int y0, int y1) {
    for (int y = y0; y < y1; ++y) {
      float* out = next.data() + size_t(y) * size_t(width);
      for (int x = 0; x < width; ++x) {
        float sum = 0;
        for (int k = -2; k <= 2; ++k)
          sum += kKernel[k + 2] *
                 across[size_t(std::clamp(y + k, 0, height - 1)) * size_t(width) + size_t(x)];
        out[x] = sum;
      }
    }
  });
}

// One image's luminance levels (cd/m²) and CIELAB chroma.
struct PerceptualImage {
  std::array<std::vector<float>, kLevels> levels;
  std::vector<ChromaAB> chroma;
};

PerceptualImage prepare(const Plane* const rgb[3], int width, int height, float luminance) {
  // Linear Rec.709 (D65).
  static constexpr RgbSpace kRec709(Matrix3{{{0.4124564f, 0.3575761f, 0.1804375f},
                                             {0.2126729f, 0.7151522f, 0.0721750f},
                                             {0.0193339f, 0.1191920f, 0.9503041f}}});
  const size_t count = size_t(width) * size_t(height);
  PerceptualImage image;
  for (auto& level : image.levels) level.resize(count);
  image.chroma.resize(count);
  parallel_rows(0, height, kDefaultRowsPerTask, [&](int y0, int y1) {
    for (int y = y0; y < y1; ++y)
      for (int x = 0; x < width; ++x) {
        float value[3];
        for (int c = 0; c < 3; ++c) value[c] = rgb[c] ? rgb[c]->at(x, y) : 0.0f;
        float xyz[3];
        to_xyz(kRec709.to_xyz, value[0], value[1], value[2], xyz);
        const size_t i = size_t(y) * size_t(width) + size_t(x);
        image.levels[0][i] = xyz[1] * luminance;
        image.chroma[i] = lab_ab(xyz, kRec709.white);
      }
  });
  for (int l = 1; l < kLevels; ++l)
    blur_level(image.levels[size_t(l) - 1], image.levels[size_t(l)], width, height);
  return image;
}

}  // namespace

int64_t perceptual_failures(const PerceptualInput& input, const PerceptualOptions& options) {
  const int width = input.width, height = input.height;
  if (width <= 0 || height <= 0) return 0;
  const PerceptualImage a = prepare(input.a, width, height, options.luminance);
  const PerceptualImage b = prepare(input.b, width, height, options.luminance);

  // How many pixels span one degree of view, and the level whose blur is about that wide.
  const float one_degree_pixels =
      float(2.0 * std::tan(double(options.field_of_view) * 0.5 * std::numbers::pi / 180.0) * 180.0 /
            std::numbers::pi);
  const float pixels_per_degree = float(width) / one_degree_pixels;
  int adaptation_level = 0;
  for (int i = 0, span = 1; i < kLevels && float(span) <= one_degree_pixels; ++i, span *= 2)
    adaptation_level = i;
  std::array<float, kLevels> cycles_per_degree{};
  cycles_per_degree[0] = 0.5f * pixels_per_degree;
  for (int i = 1; i < kLevels; ++i)
    cycles_per_degree[size_t(i)] = 0.5f * cycles_per_degree[size_t(i) - 1];
  const float peak_sensitivity = contrast_sensitivity(3.248f, 100.0f);
  std::array<float, kLevels - 2> frequency_weight{};
  for (int i = 0; i < kLevels - 2; ++i)
    frequency_weight[size_t(i)] =
        peak_sensitivity / contrast_sensitivity(cycles_per_degree[size_t(i)], 100.0f);

  std::atomic<int64_t> failures{0};
  parallel_rows(0, height, kDefaultRowsPerTask, [&](int y0, int y1) {
    int64_t failed = 0;
    for (int y = y0; y < y1; ++y)
      for (int x = 0; x < width; ++x) {
        const size_t p = size_t(y) * size_t(width) + size_t(x);
        auto la = [&](int l) { return a.levels[size_t(l)][p]; };
        auto lb = [&](int l) { return b.levels[size_t(l)][p]; };
        std::array<float, kLevels - 2> contrast{};
        float contrast_sum = 0;
        for (int i = 0; i < kLevels - 2; ++i) {
          const float numerator =
              std::max(std::fabs(la(i) - la(i + 1)), std::fabs(lb(i) - lb(i + 1)));
          const float denominator = std::max({std::fabs(la(i + 2)), std::fabs(lb(i + 2)), 1.0e-5f});
          contrast[size_t(i)] = numerator / denominator;
          contrast_sum += contrast[size_t(i)];
        }
        contrast_sum = std::max(contrast_sum, 1.0e-5f);
        const float adapt = std::max(0.5f * (la(adaptation_level) + lb(adaptation_level)), 1.0e-5f);
        float factor = 0;
        for (int i = 0; i < kLevels - 2; ++i) {
          const size_t s = size_t(i);
          const float masking =
              visual_masking(contrast[s] * contrast_sensitivity(cycles_per_degree[s], adapt));
          factor += contrast[s] * frequency_weight[s] * masking / contrast_sum;
        }
        factor = clamp_factor(factor);
        bool fails = std::fabs(la(0) - lb(0)) / threshold_vs_intensity(adapt) > factor;
        if (!fails) {
          const float colour_scale = adapt < 10.0f ? (adapt / 10.0f) * (adapt / 10.0f) : 1.0f;
          const float da = a.chroma[p].a - b.chroma[p].a, db = a.chroma[p].b - b.chroma[p].b;
          fails = (da * da + db * db) * colour_scale > factor;
        }
        failed += fails ? 1 : 0;
      }
    failures += failed;
  });
  return failures.load();
}

int64_t perceptual_failures_like_idiff(const IdiffImage& a, const IdiffImage& b) {
  // OIIO 2.4.7's constants and operation order (imagebufalgo_yee.cpp), so the float results
  // are idiff's: Adobe RGB (1998) to XYZ.
  static constexpr RgbSpace kAdobeRgb(Matrix3{{{0.576700f, 0.185556f, 0.188212f},
                                               {0.297361f, 0.627355f, 0.0752847f},
                                               {0.0270328f, 0.0706879f, 0.991248f}}});
  // adapt is 1e-5 (< 10), so compare_Yee's colour scale is (1 - (10 - 1) / 10)² in float.
  float colour_scale = 1.0f - (10.0f - 1.0f) / 10.0f;
  colour_scale = colour_scale * colour_scale;
  const Image& ia = *a.pixels;
  const Image& ib = *b.pixels;
  const int x0 = std::min(a.x, b.x), y0 = std::min(a.y, b.y);
  const int x1 = std::max(a.x + ia.width(), b.x + ib.width());
  const int y1 = std::max(a.y + ia.height(), b.y + ib.height());
  int64_t failures = 0;
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) {
      float xyz_a[3], xyz_b[3];
      to_xyz(kAdobeRgb.to_xyz, idiff_value(a, 0, x, y), idiff_value(a, 1, x, y),
             idiff_value(a, 2, x, y), xyz_a);
      to_xyz(kAdobeRgb.to_xyz, idiff_value(b, 0, x, y), idiff_value(b, 1, x, y),
             idiff_value(b, 2, x, y), xyz_b);
      const ChromaAB lab_a = lab_ab(xyz_a, kAdobeRgb.white), lab_b = lab_ab(xyz_b, kAdobeRgb.white);
      float da = lab_a.a - lab_b.a, db = lab_a.b - lab_b.b;
      da = da * da;
      db = db * db;
      if ((da + db) * colour_scale > 1.0f) ++failures;
    }
  return failures;
}

}  // namespace inkpass
