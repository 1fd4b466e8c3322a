#pragma once
// Outline's kernels (nodes/outline.cpp), exposed for tests: edge measures on whole planes
// (clamp-to-edge addressing) and the coverage splat that gives lines their width.

#include <vector>

#include "core/aov.h"
#include "core/image.h"

namespace inkpass::nodes::kernels {

// Depths at or beyond this are the background: the AOV table's (core/aov.h).
using inkpass::kBackgroundDepth;

// 3x3 Sobel gradient magnitude sqrt(gx^2 + gy^2) at (x, y), neighbours clamped to the edge.
float sobel_magnitude(const Plane& p, int x, int y);

// Depth edge strength with the grazing-angle normalisation (method.md §4): 1/Z is linear
// in screen space on any plane, so its second difference is 0 on planes at every angle and
// large at a silhouette. Strength = max over the 2 axes whose both neighbours are
// inside of -(w(p-d) - 2 w(p) + w(p+d)) / w(p), w = 1/Z (0 for Z >= 1e9, the background).
// Positive on the near side of a depth jump only, so lines are one pixel thin.
float depth_edge_planar(const Plane& z, int x, int y);

// 1 - dot(n(p), n(q)) for the right and lower neighbours q, the larger; 0 where either is
// background (|n| < 0.5).
float normal_edge(const Plane& nx, const Plane& ny, const Plane& nz, int x, int y);

// Whole rows of the two measures above as masks (1 where over the threshold), the SIMD
// version (Highway) and the scalar reference it equals bit for bit. `mask` is a 64-byte
// aligned row padded to 16 floats (a Plane row). With `weak_mask`, the same measure over
// `weak_threshold` too, in the same pass (hysteresis's weak edges).

void depth_edges_row_simd(const Plane& z, int y, float threshold, float* mask,
                          float weak_threshold = 0, float* weak_mask = nullptr);
void depth_edges_row_reference(const Plane& z, int y, float threshold, float* mask,
                               float weak_threshold = 0, float* weak_mask = nullptr);
void normal_edges_row_simd(const Plane& nx, const Plane& ny, const Plane& nz, int y, float crease,
                           float* mask, float weak_crease = 0, float* weak_mask = nullptr);
void sobel_edges_row_simd(const Plane& p, int y, float threshold, float* mask);
void sobel_edges_row_reference(const Plane& p, int y, float threshold, float* mask);
void normal_edges_row_reference(const Plane& nx, const Plane& ny, const Plane& nz, int y,
                                float crease, float* mask, float weak_crease = 0,
                                float* weak_mask = nullptr);

// Line coverage from a one-pixel edge mask: every edge pixel e with width w_e (in pixels)
// covers p by clamp(w_e / 2 + 0.5 - |p - e|, 0, 1), and coverage is the maximum over edges.
// Across a straight line the coverage sums to w_e. `mask` and `width_px` hold image rows
// [first_row, first_row + height); `coverage` holds rows [y0, y1) (its row 0 is image row y0).
void splat_coverage(const Plane& mask, const Plane& width_px, int first_row, float max_width_px,
                    Plane& coverage, int y0, int y1);
// The same as a gather over the disk's offsets, a Highway row kernel: equal bit for bit.
struct SplatTap {  // one offset of the gather: source row (0 is y - reach), dx, |(dx, dy)|
  int row, dx;
  float distance;
};
void splat_coverage_simd(const Plane& mask, const Plane& width_px, int first_row,
                         float max_width_px, Plane& coverage, int y0, int y1);

// Object-ID edges: 1 where the right neighbour or the one below holds another ID.
// Colour edges of row y: the paper's Sobel magnitude (the largest over `channels`) above
// `threshold`, thinned to one pixel across the edge (a maximum along the gradient's main
// axis, the first of two equal ones), so a colour line is as wide as its style says.
void color_edges_row(const std::vector<const Plane*>& channels, int y, float threshold,
                     float* mask);

// Hysteresis: every pixel of `weak` (masks, > 0 an edge) within `steps` 8-connected steps of
// a pixel of `strong` through weak pixels becomes strong (Canny's linking, bounded).
void link_weak_edges(Plane& strong, const Plane& weak, int steps);

// Thin parts: the thickness, in pixels, of the surface through pixel (x, y) of the depth
// plane `z`: the shortest of its four cross-sections (the row, the column and the two
// diagonals, a diagonal step counted sqrt 2), each the run of pixels joined to (x, y) with
// no depth jump between neighbours (both hit, the farther at most `jump` times its depth
// beyond the nearer), followed at most `limit` steps each way; a run that meets the plane's
// border goes on beyond it (a region's window has at least `limit` pixels of halo, so
// that border is the frame's). 0 on the background.
float surface_thickness(const Plane& z, int x, int y, int limit, float jump);

void id_edges_row_simd(const Plane& id, int y, float* mask);
void id_edges_row_reference(const Plane& id, int y, float* mask);

}  // namespace inkpass::nodes::kernels
