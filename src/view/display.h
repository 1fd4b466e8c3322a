#pragma once
// What the viewer shows: a region of a node's output, box-filtered down for a zoomed-out
// view, as RGBA8 display code values. Colour goes the way the Write node writes a PNG
// (io/oiio_io.cpp): unpremultiplied where there is alpha, through the graph's OCIO display
// and view, NaN as 0, clamped and rounded; so the viewed Write node and the PNG that
// `inkpass comp` writes hold the same bytes. A data channel (depth, a UV coordinate) is
// shown as grey over a range, raw, as Nuke's viewer does with its gain and gamma at 1.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/image.h"

namespace inkpass::view {

struct DisplayRequest {
  // rgb: the colour (R,G,B and A; a single channel as grey; the first three channels of a
  // data image such as a normal as R,G,B). R, G, B or luminance: that value as grey through
  // the display. A: alpha as grey. Any other name: that channel as grey over [lo, hi].
  std::string channel = "rgb";
  std::optional<float> lo, hi;  // a data channel's range; absent: the region's finite extent
  Region region;                // display coordinates, inside the image's data window
  // From 1 to 8: the output is ceil(w / scale) x ceil(h / scale), each pixel the area
  // average of its scale x scale footprint (a proxy at the size a zoomed-out view shows).
  double scale = 1;
  // The image is a proxy at 1/proxy of the frame's size (graph/proxy.h) whose pixel (x, y)
  // covers the frame's [proxy x, proxy x + proxy): `region` and `scale` stay in the frame's
  // pixels, and each output pixel averages its footprint's share of the proxy's pixels.
  double proxy = 1;
  std::string display, view;  // OCIO names; empty: the config's defaults
};

struct DisplayImage {
  int width = 0, height = 0;
  // width * height * 4 bytes, top row first (not zero-filled first: every byte is written)
  std::unique_ptr<uint8_t[]> rgba;
  size_t bytes() const { return size_t(width) * size_t(height) * 4; }
  Region covers;      // the full-resolution pixels it shows (the frame's, for a proxy)
  bool data = false;  // shown as a data channel over [lo, hi]
  float lo = 0, hi = 1;
};

// The channel choices for an image's channels, in the order the viewer lists them.
std::vector<std::string> channel_choices(const std::vector<std::string>& channels);

// Throws Failure (usage, "view-channel") naming the image's channels when `channel` is not
// one of them, and (usage, "view-scale") for a scale below 1 or above 8.
DisplayImage to_display(const Image& image, const DisplayRequest& request);

}  // namespace inkpass::view
