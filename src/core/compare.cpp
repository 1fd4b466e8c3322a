#include "core/compare.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <utility>

#include "core/parallel.h"

namespace inkpass {

const char* to_string(Verdict verdict) {
  switch (verdict) {
    case Verdict::pass:
      return "PASS";
    case Verdict::warning:
      return "WARNING";
    case Verdict::failure:
      return "FAILURE";
  }
  return "FAILURE";
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

struct PlanePair {
  const Plane* a;
  const Plane* b;
};

std::vector<PlanePair> resolve_channels(const Image& a, const Image& b,
                                        const std::vector<std::string>& channels) {
  if (a.width() != b.width() || a.height() != b.height())
    throw std::invalid_argument("images differ in size");
  std::vector<PlanePair> pairs;
  pairs.reserve(channels.size());
  for (size_t i = 0; i < channels.size(); ++i) {
    const std::string& name = channels[i];
    if (std::find(channels.begin(), channels.begin() + std::ptrdiff_t(i), name) !=
        channels.begin() + std::ptrdiff_t(i))
      throw std::invalid_argument("channel '" + name + "' is listed twice");
    const Plane* pa = a.find(name);
    const Plane* pb = b.find(name);
    if (!pa || !pb)
      throw std::invalid_argument("channel '" + name + "' is missing from the " +
                                  (pa ? "second" : "first") + " image");
    pairs.push_back({pa, pb});
  }
  return pairs;
}

bool over(double err, double a, double b, double absolute, double relative) {
  // absolute >= 0, so err > absolute means a != b and the mean divided by is never 0.
  return err > absolute &&
         (relative == 0 || err / ((std::fabs(a) + std::fabs(b)) * 0.5) > relative);
}

struct ChannelAccum {
  double sum_abs = 0;
  double sum_sq = 0;
  // Below any real error, so the first pixel visited always sets the location.
  double max_error = -1;
  int max_x = -1;
  int max_y = -1;
  int64_t warn = 0;
  int64_t fail = 0;
  int64_t mismatches = 0;

  // `later` covers rows after ours: on equal maxima ours is first in scanline order.
  void merge(const ChannelAccum& later) {
    sum_abs += later.sum_abs;
    sum_sq += later.sum_sq;
    if (later.max_error > max_error) {
      max_error = later.max_error;
      max_x = later.max_x;
      max_y = later.max_y;
    }
    warn += later.warn;
    fail += later.fail;
    mismatches += later.mismatches;
  }
};

struct StripAccum {
  std::vector<ChannelAccum> channels;
  int64_t warn_pixels = 0;
  int64_t fail_pixels = 0;
  double peak = 1;
};

constexpr uint8_t kWarnFlag = 1;
constexpr uint8_t kFailFlag = 2;

void compare_strip(const std::vector<PlanePair>& pairs, int width, int y0, int y1,
                   const CompareThresholds& t, StripAccum& strip) {
  // Per-pixel flags gathered across channels, so a pixel over in several channels counts once.
  std::vector<uint8_t> flags(static_cast<size_t>(width));
  for (int y = y0; y < y1; ++y) {
    std::fill(flags.begin(), flags.end(), uint8_t(0));
    for (size_t c = 0; c < pairs.size(); ++c) {
      const float* ra = pairs[c].a->row(y);
      const float* rb = pairs[c].b->row(y);
      ChannelAccum& acc = strip.channels[c];
      for (int x = 0; x < width; ++x) {
        const double va = ra[x];
        const double vb = rb[x];
        double err = 0;
        uint8_t f = 0;
        if (std::isfinite(va) && std::isfinite(vb)) {
          err = std::fabs(va - vb);
          acc.sum_abs += err;
          acc.sum_sq += err * err;
          strip.peak = std::max(strip.peak, std::max(va, vb));
          if (over(err, va, vb, t.warn, t.warn_relative)) f |= kWarnFlag;
          if (over(err, va, vb, t.fail, t.fail_relative)) f |= kFailFlag;
        } else if (!(va == vb || (std::isnan(va) && std::isnan(vb)))) {
          err = kInf;
          f = kWarnFlag | kFailFlag;
          ++acc.mismatches;
        }
        acc.warn += f & kWarnFlag ? 1 : 0;
        acc.fail += f & kFailFlag ? 1 : 0;
        flags[size_t(x)] |= f;
        if (err > acc.max_error) {
          acc.max_error = err;
          acc.max_x = x;
          acc.max_y = y;
        }
      }
    }
    for (const uint8_t f : flags) {
      strip.warn_pixels += f & kWarnFlag ? 1 : 0;
      strip.fail_pixels += f & kFailFlag ? 1 : 0;
    }
  }
}

Verdict judge(const CompareResult& r, const CompareThresholds& t) {
  const auto reached = [&](int64_t pixels, double percent, double hard) {
    // pixels * 100 > percent * count rather than a division, so a verdict flips exactly
    // at the percentage the user typed.
    return (double(pixels) * 100.0 > percent * double(r.pixel_count) &&
            pixels > t.allow_failures) ||
           r.max_error > hard;
  };
  if (r.nonfinite_mismatches > 0 || reached(r.fail_pixels, t.fail_percent, t.hard_fail))
    return Verdict::failure;
  if (reached(r.warn_pixels, t.warn_percent, t.hard_warn)) return Verdict::warning;
  return Verdict::pass;
}

}  // namespace

CompareResult compare_images(const Image& a, const Image& b,
                             const std::vector<std::string>& channels,
                             const CompareThresholds& thresholds) {
  const std::vector<PlanePair> pairs = resolve_channels(a, b, channels);
  const int width = a.width();
  const int height = a.height();
  constexpr int rows = kDefaultRowsPerTask;

  // One partial per strip, merged in strip order below: floating-point sums then add up
  // in the same order for any thread count.
  std::vector<StripAccum> strips(size_t((height + rows - 1) / rows));
  for (auto& s : strips) s.channels.resize(pairs.size());
  parallel_rows(0, height, rows, [&](int y0, int y1) {
    compare_strip(pairs, width, y0, y1, thresholds, strips[size_t(y0 / rows)]);
  });

  std::vector<ChannelAccum> totals(pairs.size());
  CompareResult result;
  result.pixel_count = int64_t(width) * height;
  double peak = 1;
  for (const auto& s : strips) {
    for (size_t c = 0; c < pairs.size(); ++c) totals[c].merge(s.channels[c]);
    result.warn_pixels += s.warn_pixels;
    result.fail_pixels += s.fail_pixels;
    peak = std::max(peak, s.peak);
  }

  const double pixels = double(std::max<int64_t>(result.pixel_count, 1));
  double sum_abs = 0;
  double sum_sq = 0;
  for (size_t c = 0; c < pairs.size(); ++c) {
    const ChannelAccum& acc = totals[c];
    ChannelStats stats;
    stats.name = channels[c];
    stats.mean_error = acc.sum_abs / pixels;
    stats.rms_error = std::sqrt(acc.sum_sq / pixels);
    stats.max_error = std::max(acc.max_error, 0.0);
    stats.max_x = acc.max_x;
    stats.max_y = acc.max_y;
    stats.warn_count = acc.warn;
    stats.fail_count = acc.fail;
    stats.nonfinite_mismatches = acc.mismatches;
    result.channels.push_back(stats);

    sum_abs += acc.sum_abs;
    sum_sq += acc.sum_sq;
    result.nonfinite_mismatches += acc.mismatches;
    // Channels are visited in order and only a strictly larger error or an earlier pixel
    // replaces the best so far, so ties go to the first (y, x, channel).
    const bool better =
        result.max_channel < 0 || stats.max_error > result.max_error ||
        (stats.max_error == result.max_error &&
         std::pair(stats.max_y, stats.max_x) < std::pair(result.max_y, result.max_x));
    if (acc.max_x >= 0 && better) {
      result.max_error = stats.max_error;
      result.max_x = stats.max_x;
      result.max_y = stats.max_y;
      result.max_channel = int(c);
    }
  }

  const double values = pixels * double(std::max<size_t>(pairs.size(), 1));
  result.mean_error = sum_abs / values;
  result.rms_error = std::sqrt(sum_sq / values);
  result.psnr = result.rms_error == 0 ? kInf : 20.0 * std::log10(peak / result.rms_error);
  result.verdict = judge(result, thresholds);
  return result;
}

Image difference_image(const Image& a, const Image& b, const std::vector<std::string>& channels,
                       const DifferenceOptions& options) {
  const std::vector<PlanePair> pairs = resolve_channels(a, b, channels);
  Image out(a.width(), a.height());
  for (const auto& name : channels) out.add_channel(name);
  // Looked up only after every add_channel: adding may move the planes.
  std::vector<Plane*> planes;
  for (const auto& name : channels) planes.push_back(out.find(name));

  parallel_rows(0, a.height(), kDefaultRowsPerTask, [&](int y0, int y1) {
    for (int y = y0; y < y1; ++y) {
      for (size_t c = 0; c < pairs.size(); ++c) {
        const float* ra = pairs[c].a->row(y);
        const float* rb = pairs[c].b->row(y);
        float* ro = planes[c]->row(y);
        for (int x = 0; x < a.width(); ++x) {
          const float va = ra[x];
          const float vb = rb[x];
          const bool match = va == vb || (std::isnan(va) && std::isnan(vb));
          const float d = match ? 0.0f : va - vb;
          ro[x] = (options.absolute ? std::fabs(d) : d) * options.scale;
        }
      }
    }
  });
  return out;
}

float idiff_value(const IdiffImage& image, int c, int x, int y) {
  const Image& i = *image.pixels;
  x -= image.x;
  y -= image.y;
  if (c >= int(i.channels().size()) || x < 0 || y < 0 || x >= i.width() || y >= i.height())
    return 0.0f;
  return i.channels()[size_t(c)].plane.at(x, y);
}

IdiffResult compare_like_idiff(const IdiffImage& a, const IdiffImage& b, const CompareThresholds& t,
                               int64_t perceptual_failures) {
  const Image& ia = *a.pixels;
  const Image& ib = *b.pixels;
  const int x0 = std::min(a.x, b.x), y0 = std::min(a.y, b.y);
  const int x1 = std::max(a.x + ia.width(), b.x + ib.width());
  const int y1 = std::max(a.y + ia.height(), b.y + ib.height());
  const int channels = int(std::max(ia.channels().size(), ib.channels().size()));
  // idiff keeps its thresholds in float, and its counts compare as unsigned.
  const float fail = float(t.fail), warn = float(t.warn);
  const float fail_relative = float(t.fail_relative), warn_relative = float(t.warn_relative);
  IdiffResult r;
  double sum = 0, sum_squares = 0;
  float peak = 1.0f;
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) {
      bool warned = false, failed = false;
      for (int c = 0; c < channels; ++c) {
        const float va = idiff_value(a, c, x, y), vb = idiff_value(b, c, x, y);
        if (!std::isfinite(va) || !std::isfinite(vb)) {
          if (std::isnan(va) == std::isnan(vb) && std::isinf(va) == std::isinf(vb)) continue;
          if (std::isfinite(r.max_error)) {
            r.max_error = std::numeric_limits<double>::infinity();
            r.max_x = x, r.max_y = y, r.max_channel = c;
            continue;
          }
        }
        const float abs_a = std::fabs(va), abs_b = std::fabs(vb);
        const float mean_abs = float(double(abs_a) * 0.5 + double(abs_b) * 0.5);
        peak = std::max(peak, std::max(abs_a, abs_b));
        const double f = std::fabs(va - vb);
        const double relative = mean_abs > 0 ? f / mean_abs : 0;
        sum += f;
        sum_squares += f * f;
        if (!(f <= r.max_error)) {
          r.max_error = f;
          r.max_x = x, r.max_y = y, r.max_channel = c;
        }
        if (!warned && !(f <= warn) && !(relative <= warn_relative)) {
          ++r.warn_pixels;
          warned = true;
        }
        if (!failed && !(f <= fail) && !(relative <= fail_relative)) {
          ++r.fail_pixels;
          failed = true;
        }
      }
    }
  const double values = double(int64_t(x1 - x0) * int64_t(y1 - y0)) * double(channels);
  r.mean_error = values > 0 ? sum / values : 0;
  r.rms_error = values > 0 ? std::sqrt(sum_squares / values) : 0;
  r.psnr = 20.0 * std::log10(double(peak) / r.rms_error);
  r.pixel_count = std::max<int64_t>(1, int64_t(ia.width()) * int64_t(ia.height()));
  const double pixels = double(r.pixel_count);
  // idiff parses the percentages as float, then works in double.
  const double fail_limit = double(float(t.fail_percent)) / 100.0 * pixels;
  if (uint64_t(r.fail_pixels) <= uint64_t(t.allow_failures)) {
    r.verdict = Verdict::pass;
  } else if (double(r.fail_pixels) > fail_limit || r.max_error > float(t.hard_fail) ||
             double(perceptual_failures) > fail_limit) {
    r.verdict = Verdict::failure;
  } else if (double(r.warn_pixels) > double(float(t.warn_percent)) / 100.0 * pixels ||
             r.max_error > float(t.hard_warn)) {
    r.verdict = Verdict::warning;
  }
  return r;
}

}  // namespace inkpass
