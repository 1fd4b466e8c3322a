#pragma once
// Anti-aliased stroke coverage on the torus: the footprint of one stroke in one square image,
// as (offset, coverage) pairs, each texel once. Lines are capsules (a segment with round
// ends) of constant pixel width; dots are capsules of length 0. Coverage of a texel is the
// exact 1-px box filter of the stroke's cross-section at the texel centre's distance d from
// the segment, |[d - 1/2, d + 1/2] ∩ [-w/2, w/2]|, so a cross-section through the stroke sums
// to its width w in pixels at every resolution (Praun 2001 §4: constant width across levels).

#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/image.h"
#include "tam/tam.h"

namespace inkpass::tam {

struct Footprint {
  std::vector<std::int32_t> offset;  // y * stride + x in a plane of the rasterised size
  std::vector<float> coverage;       // (0, 1]
  size_t size() const { return offset.size(); }
  void clear() {
    offset.clear();
    coverage.clear();
  }
};

// Replaces `out` with the footprint of `shape` in a size x size image whose rows are
// `stride` floats apart. Strokes longer than the image wrap onto themselves: such texels
// take the coverage of the nearest copy.
void rasterize(const StrokeShape& shape, int size, std::ptrdiff_t stride, Footprint& out);

// Ink over paper: image *= 1 - coverage.
void composite(const Footprint& footprint, Plane& image);

// The stroke alone on white paper (tests and pictures).
Plane render_stroke(const StrokeShape& shape, int size);

}  // namespace inkpass::tam
