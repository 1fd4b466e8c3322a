#include "view/display.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "core/diagnostics.h"
#include "core/footprint.h"
#include "core/parallel.h"
#include "graph/node.h"
#include "graph/proxy.h"
#include "io/color.h"

namespace inkpass::view {

namespace {

// Depth AOVs mark a ray that hit nothing with 1e10 (design.md, AOV channels): an automatic
// range leaves such values out, or every depth would show as black.
constexpr float kNoHitMagnitude = 1e9f;

constexpr double kMaxScale = 8.0;

bool is_colour_channel(const std::string& c) {
  return c == "R" || c == "G" || c == "B";
}

// The planes a request reads, in the order the output uses them.
struct Source {
  std::vector<const Plane*> planes;  // colour (1 or 3) or the one data channel
  const Plane* alpha = nullptr;      // unpremultiply by it and show it (rgb with A)
  enum class Mode { colour, grey_display, luminance, raw } mode = Mode::colour;
};

Source pick(const Image& image, const std::string& channel) {
  Source s;
  const Plane* r = image.find("R");
  const Plane* g = image.find("G");
  const Plane* b = image.find("B");
  const Plane* a = image.find("A");
  if (channel == "rgb") {
    if (r && g && b) {
      s.planes = {r, g, b};
      s.alpha = a;
    } else if (image.channels().size() == 1 || (image.channels().size() == 2 && a)) {
      // As Write writes a single channel: grey through the display.
      const Channel& only =
          image.channels()[0].name == "A" && a ? image.channels()[1] : image.channels()[0];
      s.planes = {&only.plane};
      s.alpha = a;
      s.mode = Source::Mode::grey_display;
    } else {
      for (const auto& c : image.channels())
        if (s.planes.size() < 3 && c.name != "A") s.planes.push_back(&c.plane);
      while (s.planes.size() < 3) s.planes.push_back(nullptr);  // a 2-channel UV: B = 0
    }
    return s;
  }
  if (channel == "luminance") {
    if (!(r && g && b))
      fail_usage("view-channel", "luminance needs channels R, G and B; this image has " +
                                     graph::describe_channels(image.channel_names()));
    s.planes = {r, g, b};
    s.mode = Source::Mode::luminance;
    return s;
  }
  const Plane* p = image.find(channel);
  if (p == nullptr)
    fail_usage("view-channel", "the viewed image has no channel '" + channel + "'",
               "its channels: " + graph::describe_channels(image.channel_names()));
  s.planes = {p};
  s.mode = is_colour_channel(channel) ? Source::Mode::grey_display : Source::Mode::raw;
  return s;
}

struct Resample {
  std::vector<Footprint> columns, rows;  // empty at scale 1: rows are copied
  std::vector<float> column_inverse;     // 1 / columns[i].length
  Resample() = default;
  // Footprints that are each one whole pixel, the i-th at i, are rows copied.
  Resample(std::vector<Footprint> c, std::vector<Footprint> r) {
    const auto one_to_one = [](const std::vector<Footprint>& f) {
      for (size_t i = 0; i < f.size(); ++i)
        if (f[i].first != int(i) || f[i].last != int(i) || std::fabs(f[i].length - 1.0f) > 1e-6f)
          return false;
      return true;
    };
    if (one_to_one(c) && one_to_one(r)) return;
    columns = std::move(c);
    rows = std::move(r);
    for (const Footprint& f : columns) column_inverse.push_back(1.0f / f.length);
  }
  bool unit() const { return columns.empty(); }
  // The scratch filter_row needs: a row of the region, or nothing at scale 1.
  std::vector<float> scratch(const Region& region) const {
    return std::vector<float>(unit() ? 0 : size_t(region.width()));
  }
};

// Output row `oy` of one plane, `w` values into `out`: the region's pixels area-averaged over
// the output pixels' footprints; `sum` is scratch of the region's width.
void filter_row(const Plane& plane, const Region& window, const Region& region,
                const Resample& resample, int oy, float* out, int w, float* sum) {
  const int x_offset = region.x0 - window.x0;
  if (resample.unit()) {
    std::copy_n(plane.row(region.y0 + oy - window.y0) + x_offset, w, out);
    return;
  }
  const Footprint& rows = resample.rows[size_t(oy)];
  const int width = region.width();
  std::fill_n(sum, width, 0.0f);
  for (int y = rows.first; y <= rows.last; ++y) {
    const float* row = plane.row(region.y0 + y - window.y0) + x_offset;
    const float weight = rows.weight(y);
    for (int x = 0; x < width; ++x) sum[x] += weight * row[x];
  }
  // Multiplications by the footprints' inverse areas: a division a pixel was half the time.
  const float row_inverse = 1.0f / rows.length;
  for (int ox = 0; ox < w; ++ox) {
    const Footprint& columns = resample.columns[size_t(ox)];
    float total = 0.0f;
    for (int x = columns.first; x <= columns.last; ++x) total += columns.weight(x) * sum[x];
    out[ox] = total * resample.column_inverse[size_t(ox)] * row_inverse;
  }
}

// As the Write node quantises: NaN as 0, clamped, rounded to nearest, ties to even. Adding
// and subtracting 1.5 * 2^23 rounds a float in [0, 2^22) exactly as nearbyint does in the
// default rounding mode (the sum's unit in the last place is 1), in a form the compiler
// vectorises; without -ffast-math it never folds the two away.
uint8_t code_of(float f) {
  f = std::isnan(f) ? 0.0f : std::clamp(f, 0.0f, 1.0f);
  constexpr float kRoundBias = 12582912.0f;
  return uint8_t((f * 255.0f + kRoundBias) - kRoundBias);
}

}  // namespace

std::vector<std::string> channel_choices(const std::vector<std::string>& channels) {
  std::vector<std::string> choices{"rgb"};
  const auto has = [&](const char* c) {
    return std::find(channels.begin(), channels.end(), c) != channels.end();
  };
  if (has("R") && has("G") && has("B")) choices.push_back("luminance");
  for (const auto& c : channels) choices.push_back(c);
  return choices;
}

DisplayImage to_display(const Image& image, const DisplayRequest& request) {
  const double scale = request.scale;
  if (!(scale >= 1.0 && scale <= kMaxScale))
    fail_usage("view-scale",
               (std::ostringstream() << "scale must be a number from 1 to 8, got " << scale).str());
  const Region window = image.data_window();
  const double proxy = std::max(1.0, request.proxy);
  // The frame's pixels shown (those wholly inside the image's pixels), and the image's
  // pixels they fall in.
  const Region shown = request.region.intersect(
      {int(std::ceil(window.x0 * proxy)), int(std::ceil(window.y0 * proxy)),
       int(std::floor(window.x1 * proxy)), int(std::floor(window.y1 * proxy))});
  const Region region = graph::proxy_region(shown, proxy).intersect(window);
  DisplayImage out;
  out.covers = shown;
  if (shown.empty()) return out;
  const Source source = pick(image, request.channel);
  out.width = std::max(1, int(std::ceil(shown.width() / scale - 1e-9)));
  out.height = std::max(1, int(std::ceil(shown.height() / scale - 1e-9)));
  Resample resample;
  if (scale != 1.0 || proxy != 1.0) {
    // In the image's pixels, from the region's first; never past its last.
    resample = Resample(footprints(shown.x0 / proxy - region.x0,
                                   std::min(shown.x1 / proxy, double(region.x1)) - region.x0,
                                   scale / proxy, out.width),
                        footprints(shown.y0 / proxy - region.y0,
                                   std::min(shown.y1 / proxy, double(region.y1)) - region.y0,
                                   scale / proxy, out.height));
  }
  out.rgba = std::make_unique_for_overwrite<uint8_t[]>(out.bytes());
  const int w = out.width;

  if (source.mode == Source::Mode::raw) {
    // A data channel: grey over [lo, hi], no display transform.
    const Plane& plane = *source.planes[0];
    // Alpha is a coverage in [0, 1]; other data has no natural range.
    const bool alpha_channel = request.channel == "A";
    float lo = request.lo.value_or(std::numeric_limits<float>::infinity());
    float hi = request.hi.value_or(-std::numeric_limits<float>::infinity());
    if (alpha_channel) {
      lo = request.lo.value_or(0.0f);
      hi = request.hi.value_or(1.0f);
    } else if (!request.lo || !request.hi) {
      float found_lo = std::numeric_limits<float>::infinity(), found_hi = -found_lo;
      for (int y = region.y0; y < region.y1; ++y) {
        const float* row = plane.row(y - window.y0);
        for (int x = region.x0; x < region.x1; ++x) {
          const float v = row[x - window.x0];
          if (!std::isfinite(v) || std::fabs(v) >= kNoHitMagnitude) continue;
          found_lo = std::min(found_lo, v);
          found_hi = std::max(found_hi, v);
        }
      }
      if (found_lo > found_hi) found_lo = 0, found_hi = 1;  // nothing finite: all black
      if (!request.lo) lo = found_lo;
      if (!request.hi) hi = found_hi;
    }
    if (!(hi > lo)) hi = lo + 1;
    out.data = true;
    out.lo = lo;
    out.hi = hi;
    parallel_rows(0, out.height, 16, [&](int y0, int y1) {
      std::vector<float> values(static_cast<size_t>(w)), sum = resample.scratch(region);
      for (int oy = y0; oy < y1; ++oy) {
        filter_row(plane, window, region, resample, oy, values.data(), w, sum.data());
        uint8_t* px = &out.rgba[size_t(oy) * size_t(w) * 4];
        for (int ox = 0; ox < w; ++ox, px += 4) {
          px[0] = px[1] = px[2] = code_of((values[size_t(ox)] - lo) / (hi - lo));
          px[3] = 255;
        }
      }
    });
    return out;
  }

  const io::ColorTransform display = io::display_transform(request.display, request.view);
  const io::DisplayCodes8* codes = display.codes8();
  parallel_rows(0, out.height, 16, [&](int y0, int y1) {
    const int rows = y1 - y0;
    // Scratch rows for this strip: R, G, B and alpha, filtered down to the output's scale.
    Image scratch(w, rows);
    Plane& r = scratch.add_uninitialized_channel("R");
    Plane& g = scratch.add_uninitialized_channel("G");
    Plane& b = scratch.add_uninitialized_channel("B");
    Plane& a = scratch.add_uninitialized_channel("A");
    std::vector<float> sum = resample.scratch(region);
    for (int sy = 0; sy < rows; ++sy) {
      const int oy = y0 + sy;
      float* c[3] = {r.row(sy), g.row(sy), b.row(sy)};
      float* alpha = a.row(sy);
      for (size_t i = 0; i < 3; ++i) {
        if (i < source.planes.size() && source.planes[i])
          filter_row(*source.planes[i], window, region, resample, oy, c[i], w, sum.data());
        else
          std::fill_n(c[i], w, 0.0f);
      }
      if (source.alpha)
        filter_row(*source.alpha, window, region, resample, oy, alpha, w, sum.data());
      else
        std::fill_n(alpha, w, 1.0f);
      if (source.mode == Source::Mode::luminance) {
        for (int x = 0; x < w; ++x)
          c[0][x] = 0.2126f * c[0][x] + 0.7152f * c[1][x] + 0.0722f * c[2][x];
      }
      if (source.mode == Source::Mode::luminance || source.mode == Source::Mode::grey_display) {
        std::copy_n(c[0], w, c[1]);
        std::copy_n(c[0], w, c[2]);
      }
      // The file that keeps alpha stores unassociated colour (Write does the same).
      if (source.alpha)
        for (float* v : c)
          for (int x = 0; x < w; ++x)
            if (alpha[x] > 0.0f) v[x] /= alpha[x];
    }
    // The Write node's 8-bit codes: its exact code table when the transform has one.
    if (!codes) display.apply_rows(r.row(0), g.row(0), b.row(0), nullptr, w, rows, r.stride());
    for (int sy = 0; sy < rows; ++sy) {
      const float* rr = r.row(sy);
      const float* gr = g.row(sy);
      const float* br = b.row(sy);
      const float* ar = a.row(sy);
      uint8_t* px = &out.rgba[size_t(y0 + sy) * size_t(w) * 4];
      for (int x = 0; x < w; ++x, px += 4) {
        px[0] = codes ? codes->code(0, rr[x]) : code_of(rr[x]);
        px[1] = codes ? codes->code(1, gr[x]) : code_of(gr[x]);
        px[2] = codes ? codes->code(2, br[x]) : code_of(br[x]);
        px[3] = source.alpha ? code_of(ar[x]) : 255;
      }
    }
  });
  return out;
}

}  // namespace inkpass::view
