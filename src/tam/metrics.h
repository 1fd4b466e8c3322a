#pragma once
// Measurements of TAM images (docs/tam.md): mean darkness, uniformity as the standard
// deviation of local tone (a box filter about the stroke spacing, on the torus), and the
// contact sheet picture (tones across, levels down).

#include "core/image.h"
#include "tam/tam.h"

namespace inkpass::tam {

// 1 - mean(image): the tone value of an image (0 = white paper, 1 = solid ink).
double mean_darkness(const Plane& image);

// The distance between neighbouring strokes that a tone implies: parallel lines of width w
// covering a fraction `tone` of the paper are w / tone apart; dots of mean radius r are
// sqrt(pi r^2 / tone) apart. In pixels (the same at every level: widths are in pixels).
double stroke_spacing_px(const TamParams& params, double tone);

// Standard deviation of the mean darkness in box_px x box_px windows centred on every texel,
// wrapping around the edges (box_px is made odd and at most the image size).
double local_tone_std(const Plane& image, int box_px);

// The box a TAM image's uniformity is measured with: its stroke spacing, odd, at least 3.
int uniformity_box_px(const Tam& tam, int tone, int level);
// local_tone_std of image (tone, level) with that box: 0 for perfectly even strokes.
double uniformity(const Tam& tam, int tone, int level);

// All images on one sheet, tone t in column t, level l in row l, `tiles` x `tiles` copies of
// each (to show the wrap), `gap_px` of mid grey between cells.
Plane contact_sheet(const Tam& tam, int tiles = 1, int gap_px = 8);

}  // namespace inkpass::tam
