// CelShade: colour bands by quantization (method.md §2; the paper's §3-4).
//   q(c, n) = floor(c * n + 0.5) / n   (rounding: nearest, the paper's)
//   q(c, n) = floor(c * n) / n         (rounding: floor, Blender's Posterize)
// mode rgb quantizes each channel with `shades`; mode hsl converts to HSL (paper §4.1),
// quantizes S with `shades_s` and L with `shades_l`, keeps H and converts back (§4.2).
// Quantization happens in an encoding (sRGB transfer by default, as the paper's shader saw
// display values) on unpremultiplied colour clamped to [0, 1]; `min_lightness` floors L;
// `softness` (a fraction of a band) replaces each step by a smoothstep of that width.

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "nodes/cel_shade.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep
#include <hwy/highway.h>
// After highway.h: it is re-included once per target.
#include "nodes/cel_kernels.h"
#include "nodes/simd_pow-inl.h"

HWY_BEFORE_NAMESPACE();
namespace inkpass::nodes::HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;
using D = hn::ScalableTag<float>;
using V = hn::Vec<D>;

V Clamp01(D d, V v) {
  return hn::Min(hn::Max(v, hn::Zero(d)), hn::Set(d, 1.0f));
}

// x^p for x > 0, 0 otherwise.
V Power(D d, V x, float p) {
  return hn::IfThenElseZero(hn::Gt(x, hn::Zero(d)), PowerOfPositive(d, x, hn::Set(d, p)));
}

V SrgbEncode(D d, V c) {
  const auto linear = hn::Mul(c, hn::Set(d, 12.92f));
  const auto curve =
      hn::Sub(hn::Mul(hn::Set(d, 1.055f), Power(d, c, 1.0f / 2.4f)), hn::Set(d, 0.055f));
  return hn::IfThenElse(hn::Le(c, hn::Set(d, 0.0031308f)), linear, curve);
}

V SrgbDecode(D d, V c) {
  const auto linear = hn::Div(c, hn::Set(d, 12.92f));
  const auto curve = Power(d, hn::Div(hn::Add(c, hn::Set(d, 0.055f)), hn::Set(d, 1.055f)), 2.4f);
  return hn::IfThenElse(hn::Le(c, hn::Set(d, 0.04045f)), linear, curve);
}

// The staircase of method.md §2 with smooth steps: t = c*n (+0.5 for nearest); the step
// nearest to t is at m = round(t); value = m - 1 + smoothstep(-w/2, w/2, t - m), which is
// floor(t) when w = 0.
V Quantize(D d, V c, const kernels::CelParams::Quantizer& q) {
  if (q.shades <= 0) return c;
  const auto n = hn::Set(d, float(q.shades));
  auto t = hn::Add(hn::Mul(c, n), hn::Set(d, q.nearest ? 0.5f : kernels::kFloorSlack));
  V level;
  if (q.softness <= 0.0f) {
    level = hn::Floor(t);
  } else {
    const auto m = hn::Floor(hn::Add(t, hn::Set(d, 0.5f)));
    const auto u =
        Clamp01(d, hn::Add(hn::Div(hn::Sub(t, m), hn::Set(d, q.softness)), hn::Set(d, 0.5f)));
    const auto smooth = hn::Mul(hn::Mul(u, u), hn::Sub(hn::Set(d, 3.0f), hn::Add(u, u)));
    level = hn::Add(hn::Sub(m, hn::Set(d, 1.0f)), smooth);
  }
  return Clamp01(d, hn::Div(level, n));
}

void CelRows(const float* r, const float* g, const float* b, const float* a, float* out_r,
             float* out_g, float* out_b, int width, const kernels::CelParams& p) {
  const D d;
  const auto zero = hn::Zero(d);
  const auto one = hn::Set(d, 1.0f);
  for (int x = 0; x < width; x += int(hn::Lanes(d))) {
    const auto alpha = a ? hn::Load(d, a + x) : one;
    const auto has_alpha = hn::Gt(alpha, zero);
    const auto divisor = hn::IfThenElse(has_alpha, alpha, one);
    V c[3] = {hn::Div(hn::Load(d, r + x), divisor), hn::Div(hn::Load(d, g + x), divisor),
              hn::Div(hn::Load(d, b + x), divisor)};
    for (auto& v : c) {
      v = Clamp01(d, v);
      if (p.srgb) v = SrgbEncode(d, v);
    }
    const auto floor_l = hn::Set(d, p.min_lightness);
    if (!p.hsl) {
      for (auto& v : c) v = hn::Max(Quantize(d, v, p.rgb), floor_l);
    } else {
      // RGB -> HSL (method.md §2), ties resolved R, then G, then B as the reference does.
      const auto M = hn::Max(hn::Max(c[0], c[1]), c[2]);
      const auto m = hn::Min(hn::Min(c[0], c[1]), c[2]);
      const auto chroma = hn::Sub(M, m);
      const auto grey = hn::Le(chroma, zero);
      const auto safe_chroma = hn::IfThenElse(grey, one, chroma);
      auto h_r = hn::Div(hn::Sub(c[1], c[2]), safe_chroma);
      h_r = hn::IfThenElse(hn::Lt(h_r, zero), hn::Add(h_r, hn::Set(d, 6.0f)), h_r);
      const auto h_g = hn::Add(hn::Div(hn::Sub(c[2], c[0]), safe_chroma), hn::Set(d, 2.0f));
      const auto h_b = hn::Add(hn::Div(hn::Sub(c[0], c[1]), safe_chroma), hn::Set(d, 4.0f));
      auto h = hn::IfThenElse(hn::Eq(M, c[0]), h_r, hn::IfThenElse(hn::Eq(M, c[1]), h_g, h_b));
      h = hn::IfThenElseZero(hn::Not(grey), h);
      auto l = hn::Mul(hn::Add(M, m), hn::Set(d, 0.5f));
      const auto s_denominator = hn::Sub(one, hn::Abs(hn::Sub(hn::Add(l, l), one)));
      auto s = hn::IfThenElseZero(
          hn::Gt(s_denominator, zero),
          hn::Div(chroma, hn::IfThenElse(hn::Gt(s_denominator, zero), s_denominator, one)));
      s = Clamp01(d, s);
      s = Quantize(d, s, p.saturation);
      l = hn::Max(Quantize(d, l, p.lightness), floor_l);
      // HSL -> RGB, branch-free (CSS Color 4): f(n) = L - a max(-1, min(k - 3, 9 - k, 1)),
      // k = (n + 2H') mod 12, a = S min(L, 1 - L); the same values as method.md's sectors.
      const auto amplitude = hn::Mul(s, hn::Min(l, hn::Sub(one, l)));
      const float offsets[3] = {0.0f, 8.0f, 4.0f};
      for (int i = 0; i < 3; ++i) {
        auto k = hn::Add(hn::Set(d, offsets[i]), hn::Add(h, h));
        k = hn::IfThenElse(hn::Ge(k, hn::Set(d, 12.0f)), hn::Sub(k, hn::Set(d, 12.0f)), k);
        const auto ramp = hn::Max(
            hn::Set(d, -1.0f),
            hn::Min(hn::Min(hn::Sub(k, hn::Set(d, 3.0f)), hn::Sub(hn::Set(d, 9.0f), k)), one));
        c[i] = hn::Sub(l, hn::Mul(amplitude, ramp));
      }
    }
    for (auto& v : c) {
      if (p.srgb) v = SrgbDecode(d, v);
      v = hn::IfThenElseZero(has_alpha, hn::Mul(v, alpha));
    }
    hn::Store(c[0], d, out_r + x);
    hn::Store(c[1], d, out_g + x);
    hn::Store(c[2], d, out_b + x);
  }
}

// kernels::lightness_row: HSL lightness (max + min) / 2 of colour clamped to [0, 1], in the
// sRGB encoding or linear (Hatch's tone comes from it).
void LightnessRow(const float* r, const float* g, const float* b, int width, bool srgb,
                  float* out) {
  const D d;
  for (int x = 0; x < width; x += int(hn::Lanes(d))) {
    V c[3] = {Clamp01(d, hn::Load(d, r + x)), Clamp01(d, hn::Load(d, g + x)),
              Clamp01(d, hn::Load(d, b + x))};
    if (srgb)
      for (auto& v : c) v = SrgbEncode(d, v);
    const auto M = hn::Max(hn::Max(c[0], c[1]), c[2]);
    const auto m = hn::Min(hn::Min(c[0], c[1]), c[2]);
    hn::Store(hn::Mul(hn::Add(M, m), hn::Set(d, 0.5f)), d, out + x);
  }
}

}  // namespace inkpass::nodes::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
#include <algorithm>
#include <cmath>
#include <cstring>

#include "core/simd.h"
#include "nodes/node_support.h"

namespace inkpass::nodes {
HWY_EXPORT(CelRows);
HWY_EXPORT(LightnessRow);

namespace kernels {

void cel_rows_simd(const float* r, const float* g, const float* b, const float* a, float* out_r,
                   float* out_g, float* out_b, int width, const CelParams& p) {
  HWY_DYNAMIC_DISPATCH(CelRows)(r, g, b, a, out_r, out_g, out_b, width, p);
}

float quantize_reference(float c, const CelParams::Quantizer& q) {
  if (q.shades <= 0) return c;
  const float n = float(q.shades);
  float t = c * n + (q.nearest ? 0.5f : kFloorSlack);

  float level;
  if (q.softness <= 0.0f) {
    level = std::floor(t);
  } else {
    float m = std::floor(t + 0.5f);
    float u = std::clamp((t - m) / q.softness + 0.5f, 0.0f, 1.0f);
    level = (m - 1.0f) + u * u * (3.0f - (u + u));
  }
  return std::clamp(level / n, 0.0f, 1.0f);
}

float srgb_encode(float c) {
  return c <= 0.0031308f ? c * 12.92f : 1.055f * std::pow(c, 1.0f / 2.4f) - 0.055f;
}
void lightness_row_simd(const float* r, const float* g, const float* b, int width, bool srgb,
                        float* out) {
  HWY_DYNAMIC_DISPATCH(LightnessRow)(r, g, b, width, srgb, out);
}

void lightness_row_reference(const float* r, const float* g, const float* b, int width, bool srgb,
                             float* out) {
  for (int x = 0; x < width; ++x) {
    float c[3] = {std::clamp(r[x], 0.0f, 1.0f), std::clamp(g[x], 0.0f, 1.0f),
                  std::clamp(b[x], 0.0f, 1.0f)};
    if (srgb)
      for (float& v : c) v = srgb_encode(v);
    out[x] = (std::max({c[0], c[1], c[2]}) + std::min({c[0], c[1], c[2]})) * 0.5f;
  }
}

float srgb_decode(float c) {
  return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f);
}

Hsl rgb_to_hsl(float r, float g, float b) {
  const float M = std::max({r, g, b}), m = std::min({r, g, b}), C = M - m;
  float h = 0;
  if (C > 0) {
    if (M == r) {
      h = (g - b) / C;
      if (h < 0) h += 6;
    } else if (M == g) {
      h = (b - r) / C + 2;
    } else {
      h = (r - g) / C + 4;
    }
  }
  const float l = (M + m) * 0.5f;
  const float denominator = 1 - std::fabs(2 * l - 1);
  const float s = denominator > 0 ? std::clamp(C / denominator, 0.0f, 1.0f) : 0.0f;
  return {h, s, l};  // h in sectors H' = H / 60 degrees, [0, 6)
}

std::array<float, 3> hsl_to_rgb(Hsl hsl) {
  // method.md §2 (paper §4.2), sector by sector.
  const float C = (1 - std::fabs(2 * hsl.l - 1)) * hsl.s;
  const float X = C * (1 - std::fabs(std::fmod(hsl.h, 2.0f) - 1));
  const float m = hsl.l - C / 2;
  float r = 0, g = 0, b = 0;
  switch (std::min(5, int(hsl.h))) {
    case 0:
      r = C, g = X;
      break;
    case 1:
      r = X, g = C;
      break;
    case 2:
      g = C, b = X;
      break;
    case 3:
      g = X, b = C;
      break;
    case 4:
      r = X, b = C;
      break;
    default:
      r = C, b = X;
      break;
  }
  return {r + m, g + m, b + m};
}

void cel_rows_reference(const float* r, const float* g, const float* b, const float* a,
                        float* out_r, float* out_g, float* out_b, int width, const CelParams& p) {
  for (int x = 0; x < width; ++x) {
    const float alpha = a ? a[x] : 1.0f;
    if (!(alpha > 0)) {
      out_r[x] = out_g[x] = out_b[x] = 0.0f;
      continue;
    }
    std::array<float, 3> c = {r[x] / alpha, g[x] / alpha, b[x] / alpha};
    for (auto& v : c) {
      v = std::clamp(v, 0.0f, 1.0f);
      if (p.srgb) v = srgb_encode(v);
    }
    if (!p.hsl) {
      for (auto& v : c) v = std::max(quantize_reference(v, p.rgb), p.min_lightness);
    } else {
      Hsl hsl = rgb_to_hsl(c[0], c[1], c[2]);
      hsl.s = quantize_reference(hsl.s, p.saturation);
      hsl.l = std::max(quantize_reference(hsl.l, p.lightness), p.min_lightness);
      c = hsl_to_rgb(hsl);
    }
    out_r[x] = (p.srgb ? srgb_decode(c[0]) : c[0]) * alpha;
    out_g[x] = (p.srgb ? srgb_decode(c[1]) : c[1]) * alpha;
    out_b[x] = (p.srgb ? srgb_decode(c[2]) : c[2]) * alpha;
  }
}

}  // namespace kernels

namespace {

class CelShadeNode : public graph::PixelNode {
 public:
  explicit CelShadeNode(const Params& params) {
    const bool nearest = params.string("rounding") == "nearest";
    const float softness = float(params.number("softness"));
    p_.hsl = params.string("mode") == "hsl";
    p_.srgb = params.string("encoding") == "srgb";
    p_.min_lightness = float(params.number("min_lightness"));
    p_.rgb = {int(params.integer("shades")), nearest, softness};
    p_.saturation = {int(params.integer("shades_s")), nearest, softness};
    p_.lightness = {int(params.integer("shades_l")), nearest, softness};
  }

  InferResult infer(const InferArgs& args) override {
    const ImageFormat& in = *args.inputs[0];
    rgb_ = {in.channel_index("R"), in.channel_index("G"), in.channel_index("B")};
    alpha_ = in.channel_index("A");
    channels_ = in.channels.size();
    InferResult result;
    result.outputs.push_back(in);
    return result;
  }

  void process_row(const RowArgs& args) const override {
    const float* const* in = args.inputs[0];
    for (size_t c = 0; c < channels_; ++c)
      if (int(c) != rgb_[0] && int(c) != rgb_[1] && int(c) != rgb_[2])
        std::memcpy(args.outputs[c], in[c], sizeof(float) * size_t(args.width));
    auto rows = simd_enabled() ? kernels::cel_rows_simd : kernels::cel_rows_reference;
    rows(in[rgb_[0]], in[rgb_[1]], in[rgb_[2]], alpha_ >= 0 ? in[alpha_] : nullptr,
         args.outputs[rgb_[0]], args.outputs[rgb_[1]], args.outputs[rgb_[2]], args.width, p_);
  }

 private:
  kernels::CelParams p_;
  std::array<int, 3> rgb_{};
  int alpha_ = -1;
  size_t channels_ = 0;
};

}  // namespace

const NodeSpec& cel_shade_spec() {
  static const NodeSpec spec{
      "CelShade",
      "hand-drawn",
      "Cel shading by quantization (method.md 2): flat colour bands. hsl mode (the paper's "
      "improved one) bands only saturation and lightness and keeps hue, so texture detail stays.",
      NodeKind::pixel,
      {InputSpec{"image",
                 "The colour to band (premultiplied); needs R, G and B.",
                 false,
                 0,
                 {"R", "G", "B"}}},
      {OutputSpec{"image", "The banded colour, with the input's channels."}},
      {ParamSpec{"mode",
                 ParamType::choice,
                 "hsl",
                 "rgb: band each channel; hsl: band S and L, keep H.",
                 0,
                 0,
                 {"hsl", "rgb"}},
       ParamSpec{"shades",
                 ParamType::integer,
                 4,
                 "Bands per channel in rgb mode (0: no banding).",
                 0,
                 256,
                 {}},
       ParamSpec{"shades_s",
                 ParamType::integer,
                 3,
                 "Saturation bands in hsl mode (0: keep S).",
                 0,
                 256,
                 {}},
       ParamSpec{"shades_l",
                 ParamType::integer,
                 4,
                 "Lightness bands in hsl mode (0: keep L).",
                 0,
                 256,
                 {}},
       ParamSpec{"rounding",
                 ParamType::choice,
                 "nearest",
                 "nearest: floor(c n + 0.5) / n (the paper's); floor: floor(c n) / n (Blender's "
                 "Posterize).",
                 0,
                 0,
                 {"nearest", "floor"}},
       ParamSpec{
           "encoding",
           ParamType::choice,
           "srgb",
           "Quantize in sRGB-encoded values (as the paper's shader saw them) or in linear light.",
           0,
           0,
           {"srgb", "linear"}},
       ParamSpec{"min_lightness",
                 ParamType::number,
                 0.0,
                 "Floor on the banded lightness (hsl) or on each channel (rgb), in the encoding: "
                 "how dark a "
                 "band may get.",
                 0.0,
                 1.0,
                 {}},
       ParamSpec{"softness",
                 ParamType::number,
                 0.0,
                 "Width of each band edge as a fraction of a band: 0 gives hard steps, 0.1 "
                 "anti-aliased ones.",
                 0.0,
                 1.0,
                 {}}},
      [](const NodeSetup& setup) { return std::make_unique<CelShadeNode>(setup.params); }};
  return spec;
}

}  // namespace inkpass::nodes
#endif
