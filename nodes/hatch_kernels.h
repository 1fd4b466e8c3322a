#pragma once
// Hatch's pieces (nodes/hatch.cpp), exposed for tests: the tone tables of method.md §3 and
// filtered, wrap-around TAM lookups.

#include <cstdint>
#include <vector>

#include "tam/tam.h"

namespace inkpass::nodes::kernels {

// Two neighbouring images of the TAM to blend: tone indices, with -1 for blank paper and
// `tones` for solid ink, and the weight of the lighter one.
struct ToneBlend {
  int dark = 0;
  int light = 0;
  float light_weight = 0;
};

// The paper's Table 1 (for 6 tones), its non-monotonic row (0.5364..0.7351: "1 with 2")
// read as tone 1 throughout; weights are the linear distance of L from the interval's ends.
ToneBlend paper_tone_blend(float lightness);
// Breakpoints from the TAM's measured tones: darkness D = 1 - L falls between the two
// images whose mean darkness brackets it, so the expected ink coverage is D itself.
// `means`: each tone's measured darkness averaged over the levels (measured_tone_means).
ToneBlend measured_tone_blend(const std::vector<float>& means, float lightness);
std::vector<float> measured_tone_means(const tam::Tam& tam);

// Bilinear lookup with wrap-around addressing (the TAM tiles on the torus); (u, v) in texels
// of that image, pixel centres at half-integers.
float sample_wrapped(const Plane& image, float u, float v);

// Paper (1) to ink (0) at texel position (u, v) in units of the finest level, between the
// two levels around `lod` (0 = the finest; each +1 halves the resolution), for a blend.
float hatch_value(const tam::Tam& tam, const ToneBlend& blend, float u, float v, float lod);
// The mip level (0 = the finest) for a pixel that spans `texels_per_pixel` texels of the
// finest level: log2 of it, clamped at 0 (magnified: the finest level).
float footprint_lod(float texels_per_pixel);

// The same from the threshold maps (Webb 2002): continuous darkness `darkness` in one lookup

// per level, with a soft step `softness` wide in tone units.
float threshold_value(const tam::Tam& tam, float darkness, float u, float v, float lod,
                      float softness);

// The TAM laid out for SIMD gathers: every level (finest first) holds tones + 2 images, index
// 0 blank paper, 1..tones the TAM's tones, tones + 1 solid ink; threshold maps likewise, one
// per level. Sizes must halve from level to level (the mip chain hatch_value assumes).
struct PackedTam {
  std::vector<float> texels;      // all images of all levels
  std::vector<float> thresholds;  // all threshold maps
  std::vector<int32_t> offset;    // per level from the finest: first texel of image 0
  std::vector<int32_t> threshold_offset;
  std::vector<int32_t> size;  // per level from the finest
  int levels = 0;
  int tones = 0;
};
PackedTam pack_tam(const tam::Tam& tam);

// Per-pixel lookups of one row: what the reference computes with hatch_value (blends) or
// threshold_value (darkness[x] >= 0 selects it), for x < width. `dark`/`light` are tone
// indices as in ToneBlend (-1 paper, tones ink); (u, v) in texels of the finest level.
struct LookupRow {
  const int32_t* dark;
  const int32_t* light;
  const float* light_weight;
  const float* darkness;  // threshold mode; null otherwise
  const float* u;
  const float* v;
  const float* lod;
  float softness;
};
void hatch_lookup_row_simd(const PackedTam& packed, const LookupRow& row, int width, float* out);
void hatch_lookup_row_reference(const tam::Tam& tam, const LookupRow& row, int width, float* out);

}  // namespace inkpass::nodes::kernels
