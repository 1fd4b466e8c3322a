#pragma once
// The row kernels of the pixel nodes, each as its SIMD version (Highway, dynamic dispatch:
// the best target this CPU supports, chosen once) and its scalar reference (the
// specification). Exposed so tests can check SIMD == reference on every compiled target.
// Rows are 64-byte aligned and padded to 16 floats: kernels process whole vectors.

namespace inkpass::nodes::kernels {

void multiply_row_simd(const float* a, const float* b, float* out, int width);
void multiply_row_reference(const float* a, const float* b, float* out, int width);
void add_row_simd(const float* a, const float* b, float* out, int width);
void add_row_reference(const float* a, const float* b, float* out, int width);
void screen_row_simd(const float* a, const float* b, float* out, int width);
void screen_row_reference(const float* a, const float* b, float* out, int width);

// out = fg + bg * (1 - fg_alpha)
void over_row_simd(const float* fg, const float* fg_alpha, const float* bg, float* out, int width);
void over_row_reference(const float* fg, const float* fg_alpha, const float* bg, float* out,
                        int width);

// out = a (1 - t) + b t, t = mix * mask (mask null: 1)
void mix_row_simd(const float* a, const float* b, const float* mask, float mix, float* out,
                  int width);
void mix_row_reference(const float* a, const float* b, const float* mask, float mix, float* out,
                       int width);

// Nuke's Grade with blackpoint 0, whitepoint 1 and multiply folded into gain:
// v = (gain - lift) * in + lift + offset; out = v > 0 ? v^(1/gamma) : v.
struct GradeChannel {
  float scale, add, inverse_gamma;
};
void grade_row_simd(const float* in, GradeChannel g, float* out, int width);
void grade_row_reference(const float* in, GradeChannel g, float* out, int width);

}  // namespace inkpass::nodes::kernels

// Stencil references (the kernels themselves are OpenCV's; tests compare the two).
#include "core/image.h"
namespace inkpass::nodes::kernels {
int gaussian_radius(double sigma_px);
void gaussian_blur_reference(const Plane& in, Plane& out, double sigma_px);
void morphology_reference(const Plane& in, Plane& out, int radius_px, bool dilate);
}  // namespace inkpass::nodes::kernels
