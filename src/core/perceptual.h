#pragma once
// Yee's perceptual image comparison ("A Perceptual Metric for Production Testing", Hector
// Yee, Journal of Graphics Tools 9(4), 2004; the test idiff's -p runs): the number of pixels
// where a viewer would see the two images differ. Per pixel, with luminance Y in cd/m²
// (Y of the pixel's XYZ times `luminance`) blurred into levels L0..L7 (each the last blurred
// by [0.05 0.25 0.4 0.25 0.05] across and down, edges clamped):
//   contrast_i = max|La_i - La_i+1|, |Lb_i - Lb_i+1| / max(|La_i+2|, |Lb_i+2|, 1e-5), i = 0..5
//   adapt      = (La_k + Lb_k) / 2, k the level whose blur spans about one degree of view
//   factor     = clamp(sum_i contrast_i F_freq_i F_mask_i / sum_i contrast_i, 1, 10), with
//                F_freq_i = CSF(3.248, 100) / CSF(cpd_i, 100) and F_mask_i =
//                mask(contrast_i CSF(cpd_i, adapt)): Barten's contrast sensitivity (1989) and
//                Daly's visual masking (1993) at cpd_i = pixels per degree / 2^(i+1)
//   fails when |La_0 - Lb_0| / TVI(adapt) > factor (Ward Larson's threshold-versus-intensity
//   curve, 1997), or when (Δa*² + Δb*²) s > factor in CIELAB, s = (adapt / 10)² below
//   10 cd/m² (colour vision fades in the dark) and 1 above.
// Pure: no I/O.

#include <cstdint>

#include "core/compare.h"
#include "core/image.h"

namespace inkpass {

struct PerceptualOptions {
  float luminance = 100;     // cd/m² of a pixel whose Y is 1 (idiff's default)
  float field_of_view = 45;  // degrees across the image's width (idiff's default)
};

// The red, green and blue planes of two images of the same size, linear Rec.709 (inkpass's
// reading of every file). A null plane reads as 0. Results are identical for any thread count.
struct PerceptualInput {
  const Plane* a[3] = {nullptr, nullptr, nullptr};
  const Plane* b[3] = {nullptr, nullptr, nullptr};
  int width = 0, height = 0;
};
int64_t perceptual_failures(const PerceptualInput& input, const PerceptualOptions& options = {});

// idiff 2.4.7's -p exactly (OIIO v2.4.7.1's compare_Yee). It reads its luminance levels from
// channel 1 of one-channel images, which is 0 (fixed upstream in OIIO #4976), so every
// contrast is 0, the factor is 1, adapt is 1e-5 and the luminance test never fails: a pixel
// fails when 0.01 (Δa*² + Δb*²) > 1 in its CIELAB, taken from channels 0-2 read as Adobe RGB
// (1998). Over the union of the two data windows (idiff_value), in float as idiff computes.
int64_t perceptual_failures_like_idiff(const IdiffImage& a, const IdiffImage& b);

}  // namespace inkpass
