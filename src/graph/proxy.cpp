#include "graph/proxy.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

#include "core/footprint.h"
#include "core/parallel.h"

namespace inkpass::graph {

namespace {

bool in_pixels(std::string_view name) {
  return name.size() > 3 && name.substr(name.size() - 3) == "_px";
}

// Object parameters: a nested `*_px` number is the node's parameter of that name given per
// case (Outline's styles.*.width_px and its width_px), so it is scaled and clamped as that
// parameter is. Other nested `*_px` values are not screen pixels (Hatch's tam.width_px is a
// stroke's width in the texture) and stay.
void scale_nested(const NodeSpec& spec, Json& value, double proxy) {
  if (value.is_object()) {
    for (auto& [key, item] : value.items()) {
      const ParamSpec* same = in_pixels(key) ? spec.find_param(key) : nullptr;
      if (same && same->type == ParamType::number && item.is_number()) {
        item = std::clamp(item.get<double>() / proxy, same->min, same->max);
      } else {
        scale_nested(spec, item, proxy);
      }
    }
  } else if (value.is_array()) {
    for (auto& item : value) scale_nested(spec, item, proxy);
  }
}

}  // namespace

int proxy_size(int full, double s) {
  return std::max(full > 0 ? 1 : 0, int(std::ceil(full / s - 1e-6)));
}

Region proxy_region(const Region& region, double s) {
  return {int(std::floor(region.x0 / s)), int(std::floor(region.y0 / s)), proxy_size(region.x1, s),
          proxy_size(region.y1, s)};
}

Json params_at_proxy(const NodeSpec& spec, const Json& params, double proxy) {
  Json scaled = params;
  if (proxy == 1) return scaled;
  for (const ParamSpec& p : spec.params) {
    if (!scaled.contains(p.name)) continue;
    Json& value = scaled[p.name];
    if (p.type == ParamType::object) {
      scale_nested(spec, value, proxy);
    } else if (in_pixels(p.name) && p.type == ParamType::number && value.is_number()) {
      value = std::clamp(value.get<double>() / proxy, p.min, p.max);
    } else if (in_pixels(p.name) && p.type == ParamType::integer && value.is_number()) {
      // A count of pixels of at least 1 stays at least 1: a 1 px dilation does not vanish.
      const double v = value.get<double>();
      const double rounded = double(std::lround(v / proxy));
      value = int64_t(std::clamp(v >= 1 ? std::max(1.0, rounded) : rounded, p.min, p.max));
    }
  }
  return scaled;
}

std::shared_ptr<Image> sample_down(const Image& full, double proxy,
                                   const std::function<ProxySample(const std::string&)>& sample) {
  const int W = full.width(), H = full.height();
  const int w = proxy_size(W, proxy), h = proxy_size(H, proxy);
  auto out = std::make_shared<Image>(w, h);
  out->metadata() = full.metadata();
  if (full.data_window() != Region::of_size(W, H))
    throw std::logic_error("sample_down: a source's output is not its whole frame");
  const std::vector<Footprint> columns = footprints(0, W, proxy, w);
  const std::vector<Footprint> rows = footprints(0, H, proxy, h);
  // The full pixel under each footprint's centre.
  std::vector<int> middle_column(static_cast<size_t>(w)), middle_row(static_cast<size_t>(h));
  for (int x = 0; x < w; ++x) middle_column[size_t(x)] = std::min(int((x + 0.5) * proxy), W - 1);
  for (int y = 0; y < h; ++y) middle_row[size_t(y)] = std::min(int((y + 0.5) * proxy), H - 1);
  for (const auto& channel : full.channels()) {
    const Plane& in = channel.plane;
    Plane& to = out->add_uninitialized_channel(channel.name);
    const ProxySample how = sample(channel.name);
    parallel_rows(0, h, kDefaultRowsPerTask, [&](int y0, int y1) {
      std::vector<float> sum(how == ProxySample::average ? size_t(W) : 0);
      for (int y = y0; y < y1; ++y) {
        float* row = to.row(y);
        if (how != ProxySample::average) {
          const float factor = how == ProxySample::nearest_times_scale ? float(proxy) : 1.0f;
          const float* from = in.row(middle_row[size_t(y)]);
          for (int x = 0; x < w; ++x) row[x] = from[middle_column[size_t(x)]] * factor;
          continue;
        }
        const Footprint& r = rows[size_t(y)];
        std::fill(sum.begin(), sum.end(), 0.0f);
        for (int sy = r.first; sy <= r.last; ++sy) {
          const float* from = in.row(sy);
          const float weight = r.weight(sy);
          for (int x = 0; x < W; ++x) sum[size_t(x)] += weight * from[x];
        }
        for (int x = 0; x < w; ++x) {
          const Footprint& c = columns[size_t(x)];
          float total = 0;
          for (int sx = c.first; sx <= c.last; ++sx) total += c.weight(sx) * sum[size_t(sx)];
          row[x] = total / (r.length * c.length);
        }
      }
    });
  }
  return out;
}

}  // namespace inkpass::graph
