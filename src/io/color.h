#pragma once
// Colour management through OpenColorIO 2.1 (which has no built-in configs).
// Config lookup, as design.md fixes it: --colorconfig, then $OCIO, then the bundled
// samples/ocio/config.ocio (scene-linear Rec.709, sRGB display).

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "core/image.h"

namespace inkpass::io {

// The --colorconfig path for the rest of the process (empty: none).
void set_color_config_override(std::string path);

struct ColorConfigInfo {
  std::string path;
  std::string origin;  // "--colorconfig", "$OCIO" or "bundled"
  std::vector<std::string> colorspaces;
  std::vector<std::string> displays;
  std::string default_display;
};
// Loads (once; cached) and describes the config in force. Throws Failure (usage,
// "color-config") naming the file when it is missing or does not parse.
ColorConfigInfo color_config_info();

// True when the config has this colour space (by name, alias or role).
bool is_known_colorspace(const std::string& name);

// A colour transform compiled for float RGB(A), safe to apply from many threads.
class ColorTransform {
 public:
  // Applies in place to planar float rows; `alpha` may be null. Planes share size and stride.
  void apply(Plane& r, Plane& g, Plane& b, Plane* alpha = nullptr) const;
  // One row span of `width` pixels; rows `stride` floats apart.
  void apply_rows(float* r, float* g, float* b, float* a, int width, int rows,
                  std::ptrdiff_t stride) const;
  bool is_noop() const;

  struct Impl;

 private:
  friend ColorTransform make_color_transform(std::shared_ptr<const Impl>);
  std::shared_ptr<const Impl> impl_;
};

// scene_linear -> the display's view (empty names: the config's defaults). Throws Failure
// (usage, "color-display") listing the valid names when one is unknown.
ColorTransform display_transform(const std::string& display, const std::string& view);
// A colour space (name, alias or role) -> scene_linear.
ColorTransform to_scene_linear(const std::string& colorspace);
// Any two colour spaces.
ColorTransform colorspace_transform(const std::string& from, const std::string& to);

}  // namespace inkpass::io
