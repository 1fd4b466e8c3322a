#pragma once
// Proxies (issue 11): a plan compiled with CompileOptions::proxy = s computes every node at
// 1/s of the frame's size, as Nuke's proxy mode does, so a viewer fitted at 65% computes at
// 1/1.5, 0.44 of the pixels. Two things make the small frame look like the large one filtered
// down:
//
// - Sources run at full size (their outputs are cached as a full-size plan caches them), and
//   the engine samples each channel down by the source's ProxySample (core/aov.h): colour is
//   the s x s footprint's mean, a depth or normal its middle sample.
// - Every parameter in pixels, which by convention is named `*_px` (width_px, sigma_px,
//   radius_px), is divided by s and clamped to the parameter's range (an integer is rounded,
//   halves away from zero, and one of at least 1 stays at least 1). Inside an object
//   parameter, only a key that names another of the node's parameters is (Outline's
//   styles.*.width_px): Hatch's tam.width_px is in the texture's pixels, not the screen's.
//
// A proxy frame is ceil(w/s) x ceil(h/s); its pixel (x, y) covers the full frame's
// [s x, s x + s) x [s y, s y + s), clipped to the frame. s need not be whole (a viewer at 65%
// computes at 1/1.5): a mean then weighs each full pixel by the part of it inside, and the
// middle sample is the full pixel under the footprint's centre.

#include <functional>
#include <memory>
#include <string>

#include "core/aov.h"
#include "core/image.h"
#include "graph/node.h"

namespace inkpass::graph {

inline constexpr double kMaxProxy = 16;

// The size of one side at proxy `s` (a size within a millionth of a whole number of
// footprints is that number).
int proxy_size(int full, double s);

// The proxy's pixels that the frame's `region` falls in, wholly or in part.
Region proxy_region(const Region& region, double s);

// `params` (resolved, checked against `spec`) with every `*_px` value divided by `proxy`.
Json params_at_proxy(const NodeSpec& spec, const Json& params, double proxy);

// `full` (a whole frame, data window = display window) sampled down to 1/`proxy`, every
// channel by `sample(channel name)`.
std::shared_ptr<Image> sample_down(const Image& full, double proxy,
                                   const std::function<ProxySample(const std::string&)>& sample);

}  // namespace inkpass::graph
