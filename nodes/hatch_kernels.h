#pragma once
// Hatch's pieces (nodes/hatch.cpp), exposed for tests: the tone tables of method.md §3 and
// filtered, wrap-around TAM lookups.

#include <array>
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
// Each row: L from, L to, the dark tone at `from`, the light tone at `to` (-1 white paper,
// 6 black: solid ink).
struct PaperTableRow {
  float from, to;
  int dark, light;
};
inline constexpr PaperTableRow kPaperTable[] = {{0.0f, 0.0033f, 6, 5},    {0.0033f, 0.1060f, 5, 4},
                                                {0.1060f, 0.2053f, 4, 3}, {0.2053f, 0.4040f, 3, 2},
                                                {0.4040f, 0.5364f, 2, 1}, {0.5364f, 0.7351f, 1, 1},
                                                {0.7351f, 0.93f, 1, 0},   {0.93f, 1.0f, 0, -1}};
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
  std::vector<float> texels;      // all images of all levels, rows of size + 1 (wrapped)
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

// One row's inputs of the lookups, per pixel as method.md §3 gives them: the texel position
// (u, v) * repeat * finest in UV space where covered and the UVs vary, else ((x, y) + 0.5) * finest
// / scale_px on the screen, rotated; the mip level footprint_lod of the footprint (UV space: the
// larger |dUV| of the renderer's derivatives, or `footprint` when they are null, times
// repeat * finest); the tone blend of the light's lightness (the paper's table or the
// measured tones) or, for threshold maps, its darkness 1 - L; and paper (1) where UV space
// leaves an uncovered pixel blank.
enum class ToneTable { paper, measured, threshold };
struct SetupRow {
  const float* u = nullptr;  // null: screen space
  const float* v = nullptr;
  const float* dudx = nullptr;  // null: `footprint` holds |dUV| per pixel
  const float* dudy = nullptr;
  const float* dvdx = nullptr;
  const float* dvdy = nullptr;
  const float* footprint = nullptr;
  const float* alpha = nullptr;  // coverage; null: every pixel covered
  const float* lightness = nullptr;
  int x0 = 0;  // the row's first column and its row, in display coordinates
  int y = 0;
  float repeat = 1, finest = 1, scale_px = 1, cos_r = 1, sin_r = 0;
  bool no_uv_paper = false;
  ToneTable table = ToneTable::measured;
  const std::vector<float>* tone_means = nullptr;  // measured_tone_means, for `measured`
};
struct SetupOut {
  int32_t* dark;
  int32_t* light;
  float* light_weight;
  float* darkness;  // written for threshold maps only
  float* u;
  float* v;
  float* lod;
  float* paper;  // 1: blank paper, 0: the lookup
};
// A covered pixel whose UVs do not vary (all four derivatives 0, or a footprint of 0: a mesh
// without texture coordinates) is hatched in screen space, as an uncovered one is; the
// counts say how many there were, for Hatch's warning.
// The SIMD one equals the reference bit for bit but for lod, which Highway's Log2 gives
// within 2 ulps of log2f in UV space (NaN inputs aside).
struct SetupCounts {
  int covered = 0;     // UV space: pixels with coverage
  int without_uv = 0;  // of those, hatched in screen space for want of UVs
};
SetupCounts hatch_setup_row_simd(const SetupRow& row, int width, const SetupOut& out);
SetupCounts hatch_setup_row_reference(const SetupRow& row, int width, const SetupOut& out);

// out[k] = stroke[k] + (paper[k] - stroke[k]) * (paper_mask ? 1 : value), A = 1: Hatch's
// premultiplied RGBA row (rgba: four rows).
void hatch_shade_row_simd(const float* value, const float* paper_mask, int width,
                          const std::array<float, 4>& stroke, const std::array<float, 4>& paper,
                          float* const rgba[4]);
void hatch_shade_row_reference(const float* value, const float* paper_mask, int width,
                               const std::array<float, 4>& stroke,
                               const std::array<float, 4>& paper, float* const rgba[4]);

}  // namespace inkpass::nodes::kernels
