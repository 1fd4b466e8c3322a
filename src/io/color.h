#pragma once
// Colour management through OpenColorIO 2.1 (which has no built-in configs).
// Config lookup, as design.md fixes it: --colorconfig, then $OCIO, then the bundled
// samples/ocio/config.ocio (scene-linear Rec.709, sRGB display).

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/image.h"
#include "core/metadata.h"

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

// A value's 8-bit code as the Write node quantises: NaN as 0, clamped to [0, 1], x 255,
// rounded to nearest even.
inline uint8_t code8(float f) {
  f = std::isnan(f) ? 0.0f : std::clamp(f, 0.0f, 1.0f);
  return uint8_t(std::nearbyint(f * 255.0f));
}

// A display transform's 8-bit codes, exactly what apply_rows and then the Write node's
// quantisation (NaN as 0, clamped to [0, 1], x 255, rounded to nearest even) give, without the
// transform per pixel. It exists for transforms whose channels do not mix (OCIO's
// hasChannelCrosstalk() is false): each channel's code is then a function of its own input
// alone, which for a display curve steps up 255 times. The 255 least inputs at which it
// steps are found once, by bisection over the float bit patterns through the transform
// itself; a table over the top 16 bits of the (order-preserving) bit pattern gives the code at
// the bottom of each bucket, so a lookup compares against at most the few steps inside one.
class ColorTransform;
class DisplayCodes8 {
 public:
  // Null when the transform mixes channels or a channel's codes do not rise with its input
  // (checked against the transform on each step's neighbours and 8 inputs per bucket).
  static std::unique_ptr<const DisplayCodes8> of(const ColorTransform& transform);

  uint8_t code(int channel, float value) const {
    uint32_t bits;
    std::memcpy(&bits, &value, sizeof bits);
    if ((bits & 0x7fffffffu) > 0x7f800000u) return nan_code_[size_t(channel)];
    const uint32_t key = ordered(bits);
    const Channel& c = channels_[size_t(channel)];
    unsigned k = c.bucket_code[key >> 16];
    // A fixed number of compares (1 for sRGB: no bucket spans more than two codes), which
    // the CPU predicts; step[256] is above every key.
    for (unsigned i = 0; i < c.walk; ++i) k += key >= c.step[k + 1];
    return uint8_t(k);
  }

  // Bit patterns in the order of the floats they are: -inf < ... < -0 < +0 < ... < +inf.
  static uint32_t ordered(uint32_t bits) {
    return (bits & 0x80000000u) ? ~bits : bits | 0x80000000u;
  }

 private:
  struct Channel {
    // step[k]: the least input (ordered) whose code is >= k; step[256] above every input
    std::array<uint32_t, 257> step{};
    std::vector<uint8_t> bucket_code;  // per key >> 16: the code of the bucket's least input
    unsigned walk = 0;                 // the most codes past bucket_code in one bucket
  };
  std::array<Channel, 3> channels_;
  std::array<uint8_t, 3> nan_code_{};
};

// A colour transform compiled for float RGB(A), safe to apply from many threads.
class ColorTransform {
 public:
  // Applies in place to planar float rows; `alpha` may be null. Planes share size and stride.
  void apply(Plane& r, Plane& g, Plane& b, Plane* alpha = nullptr) const;
  // One row span of `width` pixels; rows `stride` floats apart.
  void apply_rows(float* r, float* g, float* b, float* a, int width, int rows,
                  std::ptrdiff_t stride) const;
  bool is_noop() const;
  // The transform's exact 8-bit codes, built on first use (a few ms) and kept with the
  // transform; null when its channels mix or a channel's codes do not rise with its input.
  const DisplayCodes8* codes8() const;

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

// What a written file records of the colour management that made it (docs/conventions.md):
// "inkpass/ocio:config" (the config's name and file) always; for a file through a display
// transform its "inkpass/ocio:display" and "inkpass/ocio:view" (defaults resolved); for a
// scene-linear EXR, "oiio:ColorSpace" naming the config's scene_linear colour space, which
// Read and OIIO take back. Throws as display_transform does for unknown names.
Metadata display_record(const std::string& display, const std::string& view);
Metadata scene_linear_record();

// What a file says of its colour values, for file_to_scene_linear.
struct FileColour {
  std::string path;                         // for the config's file rules
  std::string declared;                     // its oiio:ColorSpace ("" when it does not say)
  std::optional<Chromaticities> primaries;  // an EXR's chromaticities attribute
  bool is_float = true;                     // float or half, else integer codes
};
// The transform from a file's colour values to the config's scene_linear, never by a
// hard-coded colour-space name (docs/conventions.md, "colour spaces of inputs"):
//  1. `chosen` (Read's colorspace parameter) when given: a colour space, alias or role;
//  2. the file's oiio:ColorSpace, when the config knows the name;
//  3. the file's own description: its primaries (Rec.709 when it gives none) and its
//     encoding (sRGB or a pure gamma when it says so or holds integer codes, else linear),
//     carried into the config through its aces_interchange role (nothing at all where that
//     is the scene_linear already);
//  4. the config's file rules for the path, when a rule other than Default matches;
//  5. its roles: scene_linear for float files, matte_paint (then color_picking) for integer.
// `used`, when given, receives which it was, for messages. Throws Failure (usage,
// "color-space") naming an unknown `chosen`.
ColorTransform file_to_scene_linear(const std::string& chosen, const FileColour& file,
                                    std::string* used = nullptr);

}  // namespace inkpass::io
