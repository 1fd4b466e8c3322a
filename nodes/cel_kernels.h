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
  Quantizer rgb, saturation, lightness;
};

// One row span of premultiplied colour (a may be null: opaque) into out_*.
void cel_rows_simd(const float* r, const float* g, const float* b, const float* a, float* out_r,
                   float* out_g, float* out_b, int width, const CelParams& p);
void cel_rows_reference(const float* r, const float* g, const float* b, const float* a,
                        float* out_r, float* out_g, float* out_b, int width, const CelParams& p);

float quantize_reference(float c, const CelParams::Quantizer& q);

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
