#pragma once
// Numeric comparison of two images, with OIIO idiff's (2.4) thresholds and verdicts. Pure:
// no I/O and no command line, so `inkpass diff` and the tests share one definition of
// "these images match".
//
// Non-finite values: a pair that is NaN in both images, or the same infinity in both, is a
// match (error 0). Any other pair with a NaN or an infinity is a mismatch: its error is
// +inf, it is over every threshold (the hard ones included), and it makes the verdict
// FAILURE whatever the thresholds. Mismatches are left out of the mean and RMS sums, which
// would otherwise be inf or NaN and hide the finite errors; they are counted instead.

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "core/image.h"

namespace inkpass {

// A value is over a threshold when |a-b| > abs and (relative == 0 or
// |a-b| / ((|a|+|b|)/2) > relative). A verdict level is reached when the pixels over it
// are more than `percent` % of all pixels and more than allow_failures, or when any
// |a-b| > hard.
struct CompareThresholds {
  double fail = 1e-6;
  double fail_relative = 0;
  double fail_percent = 0;  // 0-100
  double hard_fail = std::numeric_limits<double>::infinity();
  double warn = 1e-6;
  double warn_relative = 0;
  double warn_percent = 0;  // 0-100
  double hard_warn = std::numeric_limits<double>::infinity();
  // idiff applies it to both levels: up to this many pixels may differ by any amount and
  // the images still match.
  int64_t allow_failures = 0;
};

enum class Verdict { pass, warning, failure };
// "PASS", "WARNING", "FAILURE", as idiff prints them.
const char* to_string(Verdict verdict);

struct ChannelStats {
  std::string name;
  double mean_error = 0;  // of |a-b| over all pixels
  double rms_error = 0;
  double max_error = 0;  // +inf when the channel has a non-finite mismatch
  // First pixel in scanline order with max_error; (-1, -1) for an empty image.
  int max_x = -1;
  int max_y = -1;
  int64_t warn_count = 0;  // pixels whose value in this channel is over the warn threshold
  int64_t fail_count = 0;
  int64_t nonfinite_mismatches = 0;
  bool operator==(const ChannelStats&) const = default;
};

struct CompareResult {
  int64_t pixel_count = 0;
  std::vector<ChannelStats> channels;  // in the order they were asked for
  double mean_error = 0;               // over every compared value
  double rms_error = 0;
  // 20 log10(peak / RMS), peak being the largest finite value in either image but at
  // least 1 (idiff's definition); +inf when RMS is 0.
  double psnr = std::numeric_limits<double>::infinity();
  double max_error = 0;
  // First location in scanline order (y, then x, then channel) with max_error; max_channel
  // indexes `channels`. -1 when nothing was compared.
  int max_x = -1;
  int max_y = -1;
  int max_channel = -1;
  int64_t warn_pixels = 0;  // pixels with any compared channel over the warn threshold
  int64_t fail_pixels = 0;
  int64_t nonfinite_mismatches = 0;  // values, over all channels
  Verdict verdict = Verdict::pass;
  bool operator==(const CompareResult&) const = default;
};

// Compares the named channels of two images of the same size. Channels are matched by name,
// so their order inside each image does not matter. Results are identical for any thread
// count. Throws std::invalid_argument when the sizes differ, or a name is missing from
// either image or given twice.
CompareResult compare_images(const Image& a, const Image& b,
                             const std::vector<std::string>& channels,
                             const CompareThresholds& thresholds);

// idiff 2.4.7's own comparison and verdict, for `inkpass diff --idiff-compat`
// (docs/conventions.md; read from OIIO v2.4.7.1's idiff.cpp and compare_value, and tested
// against the idiff binary). Where it differs from compare_images:
//  - channels are matched by index, not name; one an image lacks is 0;
//  - the union of the two data windows is compared, in display coordinates; a pixel outside
//    one image's window is 0 there (no size check); percentages are of A's window;
//  - |a-b| is taken in float; a value is over a threshold when it is over the absolute one
//    and its relative error is over the relative one (0: any);
//  - NaN against NaN and an infinity against an infinity (either sign) are equal; another
//    non-finite pair sets the max error to +inf once and is not counted; after that such
//    pairs are counted as their IEEE difference says;
//  - the verdict is PASS whenever at most allow_failures pixels fail (warnings alone, and
//    the hard thresholds, included); else FAILURE when the failing pixels are over
//    fail_percent or the max error over hard_fail; else WARNING when the warning pixels are
//    over warn_percent or the max error over hard_warn; else PASS.
struct IdiffImage {
  const Image* pixels = nullptr;  // the data window
  int x = 0, y = 0;               // its place in display coordinates
};
// Channel c at (x, y) in display coordinates, 0 outside the image's window or channels, as
// idiff reads a pixel.
float idiff_value(const IdiffImage& image, int c, int x, int y);
struct IdiffResult {
  double mean_error = 0, rms_error = 0, psnr = 0, max_error = 0;
  int max_x = 0, max_y = 0, max_channel = 0;  // display coordinates, channel index
  int64_t warn_pixels = 0, fail_pixels = 0;
  int64_t pixel_count = 1;  // of A's data window (at least 1), as idiff's percentages use
  Verdict verdict = Verdict::pass;
};
// `perceptual_failures` (idiff -p: perceptual_failures_like_idiff, else 0) fails the images
// when over fail_percent, as idiff 2.4.7 judges it: only once more than allow_failures pixels
// fail numerically.
IdiffResult compare_like_idiff(const IdiffImage& a, const IdiffImage& b,
                               const CompareThresholds& thresholds,
                               int64_t perceptual_failures = 0);

struct DifferenceOptions {
  bool absolute = false;  // |a-b| instead of the signed a-b
  float scale = 1;
};

// An image of `channels` (same preconditions as compare_images) holding (a-b) * scale.
// Matching non-finite pairs are 0, as compare_images counts them; mismatching ones keep
// what IEEE arithmetic gives (NaN or an infinity), so they stay visible.
Image difference_image(const Image& a, const Image& b, const std::vector<std::string>& channels,
                       const DifferenceOptions& options = {});

}  // namespace inkpass
