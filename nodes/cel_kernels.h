#pragma once
// CelShade's kernels (nodes/cel_shade.cpp): the per-row SIMD version and its scalar
// reference (the specification), plus the colour conversions tests check on their own.

#include <array>

namespace inkpass::nodes::kernels {

// floor(c n) puts a value that is exactly on a band, k / n, in band k - 1 whenever c n
// rounds to just under k (0.6f * 5 = 2.9999998f), so cel of cel would not be cel: floor
// rounding adds this much of a band first.
inline constexpr float kFloorSlack = 1e-4f;

struct CelParams {
  struct Quantizer {
    int shades = 0;  // 0: leave the value as it is
    bool nearest = true;
    float softness = 0.0f;  // band-edge width, a fraction of a band
  };
  bool hsl = true;
  bool srgb = true;
  float min_lightness = 0.0f;
  float gain = 1.0f;  // 2^exposure, applied to the unpremultiplied colour before the clamp
  Quantizer rgb, saturation, lightness;
};

// One row of CelShade's input (all rows padded to whole 16-float vectors).
struct CelRow {
  const float* r = nullptr;  // the colour to band, or the light when albedo is set,
  const float* g = nullptr;  // premultiplied by a
  const float* b = nullptr;
  const float* a = nullptr;  // coverage; null: opaque
  // When set: out = banded * albedo (albedo premultiplied by coverage, as renderers write
  // it); otherwise out = banded * a.
  std::array<const float*, 3> albedo{};
  // Per-pixel band-edge widths (band fractions, > 0) of the quantized values, rgb: R, G, B;
  // hsl: [1] S, [2] L. Null: the quantizer's softness.
  std::array<const float*, 3> edge{};
  // This row's values from cel_values_row (rgb: R, G, B; hsl: H', S, L), when the caller has
  // them (softness_px computes them for the gradients); null: computed from r, g, b.
  std::array<const float*, 3> values{};
};

// One row into out_*.
void cel_rows_simd(const CelRow& in, float* out_r, float* out_g, float* out_b, int width,
                   const CelParams& p);
void cel_rows_reference(const CelRow& in, float* out_r, float* out_g, float* out_b, int width,
                        const CelParams& p);

// The values CelShade quantizes, before quantizing: rgb: the encoded R, G, B; hsl: H', S, L.
// Uncovered pixels give 0.
void cel_values_row_simd(const CelRow& in, int width, const CelParams& p,
                         const std::array<float*, 3>& values);
void cel_values_row_reference(const CelRow& in, int width, const CelParams& p,
                              const std::array<float*, 3>& values);

// Band-edge widths in pixels (CelShade's softness_px): the smoothstep of a band edge spans
// `softness_px` pixels of the value's gradient, w = min(1, max(softness, softness_px n |grad v|)),
// at least kMinEdgeWidth. |grad v| from central differences between usable neighbours,
// one-sided where a neighbour is not usable (uncovered, or outside the window), as Hatch's
// footprint. Each row has one readable float before x = 0 and after width; `usable` rows
// hold 1 or 0 (0 in that padding), and a missing row above or below is a row of zeros.
struct EdgeRows {
  const float* value[3];   // the rows above, at and below
  const float* usable[3];  // likewise
};
inline constexpr float kMinEdgeWidth = 1e-3f;
void band_edge_row_simd(const EdgeRows& rows, int width, float shades, float softness,
                        float softness_px, float* out);
void band_edge_row_reference(const EdgeRows& rows, int width, float shades, float softness,
                             float softness_px, float* out);

// `edge`: the band-edge width at this pixel, or the quantizer's softness when negative.
float quantize_reference(float c, const CelParams::Quantizer& q, float edge = -1.0f);

// HSL lightness (max + min) / 2 of a row of colour clamped to [0, 1], sRGB-encoded first when
// `srgb` (Hatch's tone). The SIMD version's sRGB curve uses Highway's exp/log: it matches
// the reference's powf within two float epsilons (tests/handdrawn/hatch_test.cpp).
void lightness_row_simd(const float* r, const float* g, const float* b, int width, bool srgb,
                        float* out);
void lightness_row_reference(const float* r, const float* g, const float* b, int width, bool srgb,
                             float* out);
float srgb_encode(float c);
float srgb_decode(float c);

struct Hsl {
  float h;  // H' = hue / 60 degrees, in [0, 6)
  float s, l;
};
Hsl rgb_to_hsl(float r, float g, float b);  // method.md §2 (paper §4.1), inputs in [0, 1]
std::array<float, 3> hsl_to_rgb(Hsl hsl);   // method.md §2 (paper §4.2)

}  // namespace inkpass::nodes::kernels
