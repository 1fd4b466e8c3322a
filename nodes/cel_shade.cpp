// CelShade: colour bands by quantization (method.md §2; the paper's §3-4).
//   q(c, n) = floor(c * n + 0.5) / n   (rounding: nearest, the paper's)
//   q(c, n) = floor(c * n) / n         (rounding: floor, Blender's Posterize)
// mode rgb quantizes each channel with `shades`; mode hsl converts to HSL (paper §4.1),
// quantizes S with `shades_s` and L with `shades_l`, keeps H and converts back (§4.2).
// Quantization happens in an encoding (sRGB transfer by default, as the paper's shader saw
// display values) on unpremultiplied colour clamped to [0, 1]; `min_lightness` floors L;
// `softness` (a fraction of a band) replaces each step by a smoothstep of that width;
// `softness_px` sets that width per pixel so the smoothstep spans that many pixels of the
// value's gradient: w = softness_px * n * |grad v| (a screen-space fwidth, as toon shaders
// anti-alias their steps). With `albedo` linked the image is the light (the paper's Cbright,
// method.md §1) and out = q(light) * albedo: banding the light keeps texture detail and
// leaves a white surface its colour; `exposure` scales the colour by 2^stops first.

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

HWY_INLINE V Clamp01(D d, V v) {
  return hn::Min(hn::Max(v, hn::Zero(d)), hn::Set(d, 1.0f));
}

// The sRGB curves for c in [0, 1] (the curve's lanes see x >= 0.0031308 and >= 0.052, where
// FastPower holds; the others take the linear segment).
HWY_INLINE V SrgbEncode(D d, V c) {
  const auto linear = hn::Mul(c, hn::Set(d, 12.92f));
  const auto curve =
      hn::MulSub(hn::Set(d, 1.055f), FastPower(d, c, 1.0f / 2.4f), hn::Set(d, 0.055f));
  return hn::IfThenElse(hn::Le(c, hn::Set(d, 0.0031308f)), linear, curve);
}

HWY_INLINE V SrgbDecode(D d, V c) {
  const auto linear = hn::Mul(c, hn::Set(d, 1.0f / 12.92f));
  const auto curve =
      FastPower(d, hn::Mul(hn::Add(c, hn::Set(d, 0.055f)), hn::Set(d, 1.0f / 1.055f)), 2.4f);
  return hn::IfThenElse(hn::Le(c, hn::Set(d, 0.04045f)), linear, curve);
}

// The staircase of method.md §2 with smooth steps: t = c*n (+0.5 for nearest); the step
// nearest to t is at m = round(t); value = m - 1 + smoothstep(-w/2, w/2, t - m), which is
// floor(t) when w = 0. `edge`: per-pixel widths w, or null for the quantizer's softness.
HWY_INLINE V Quantize(D d, V c, const kernels::CelParams::Quantizer& q, const float* edge, int x) {
  if (q.shades <= 0) return c;
  const auto n = hn::Set(d, float(q.shades));
  auto t = hn::Add(hn::Mul(c, n), hn::Set(d, q.nearest ? 0.5f : kernels::kFloorSlack));
  V level;
  if (!edge && q.softness <= 0.0f) {
    level = hn::Floor(t);
  } else {
    const auto width = edge ? hn::Load(d, edge + x) : hn::Set(d, q.softness);
    const auto m = hn::Floor(hn::Add(t, hn::Set(d, 0.5f)));
    const auto u = Clamp01(d, hn::Add(hn::Div(hn::Sub(t, m), width), hn::Set(d, 0.5f)));
    const auto smooth = hn::Mul(hn::Mul(u, u), hn::Sub(hn::Set(d, 3.0f), hn::Add(u, u)));
    level = hn::Add(hn::Sub(m, hn::Set(d, 1.0f)), smooth);
  }
  return Clamp01(d, hn::Div(level, n));
}

// The pixel's colour unpremultiplied, scaled by the gain, clamped to [0, 1] and encoded.
HWY_INLINE void LoadColour(D d, const kernels::CelRow& in, const kernels::CelParams& p, int x,
                           V alpha, V c[3]) {
  const auto divisor = hn::IfThenElse(hn::Gt(alpha, hn::Zero(d)), alpha, hn::Set(d, 1.0f));
  const auto gain = hn::Set(d, p.gain);
  const float* rgb[3] = {in.r, in.g, in.b};
  // Opaque and empty pixels divide by 1: skip the divisions where every lane does.
  const bool unpremultiply = !hn::AllTrue(d, hn::Eq(divisor, hn::Set(d, 1.0f)));
  for (int i = 0; i < 3; ++i) {
    const auto v = hn::Load(d, rgb[i] + x);
    c[i] = Clamp01(d, hn::Mul(unpremultiply ? hn::Div(v, divisor) : v, gain));
    if (p.srgb) c[i] = SrgbEncode(d, c[i]);
  }
}

// RGB -> HSL (method.md §2), ties resolved R, then G, then B as the reference does.
HWY_INLINE void ToHsl(D d, const V c[3], V& h, V& s, V& l) {
  const auto zero = hn::Zero(d);
  const auto one = hn::Set(d, 1.0f);
  const auto M = hn::Max(hn::Max(c[0], c[1]), c[2]);
  const auto m = hn::Min(hn::Min(c[0], c[1]), c[2]);
  const auto chroma = hn::Sub(M, m);
  const auto grey = hn::Le(chroma, zero);
  const auto safe_chroma = hn::IfThenElse(grey, one, chroma);
  // The sector's numerator first, so one division serves the three cases.
  const auto is_r = hn::Eq(M, c[0]), is_g = hn::AndNot(is_r, hn::Eq(M, c[1]));
  const auto numerator = hn::IfThenElse(
      is_r, hn::Sub(c[1], c[2]), hn::IfThenElse(is_g, hn::Sub(c[2], c[0]), hn::Sub(c[0], c[1])));
  const auto ratio = hn::Div(numerator, safe_chroma);
  const auto h_r = hn::IfThenElse(hn::Lt(ratio, zero), hn::Add(ratio, hn::Set(d, 6.0f)), ratio);
  h = hn::IfThenElse(is_r, h_r,
                     hn::Add(ratio, hn::IfThenElse(is_g, hn::Set(d, 2.0f), hn::Set(d, 4.0f))));
  h = hn::IfThenElseZero(hn::Not(grey), h);
  l = hn::Mul(hn::Add(M, m), hn::Set(d, 0.5f));
  const auto s_denominator = hn::Sub(one, hn::Abs(hn::Sub(hn::Add(l, l), one)));
  s = hn::IfThenElseZero(
      hn::Gt(s_denominator, zero),
      hn::Div(chroma, hn::IfThenElse(hn::Gt(s_denominator, zero), s_denominator, one)));
  s = Clamp01(d, s);
}

void CelValuesRow(const kernels::CelRow& in, int width, const kernels::CelParams& p,
                  const std::array<float*, 3>& values) {
  const D d;
  for (int x = 0; x < width; x += int(hn::Lanes(d))) {
    const auto alpha = in.a ? hn::Load(d, in.a + x) : hn::Set(d, 1.0f);
    const auto covered = hn::Gt(alpha, hn::Zero(d));
    V c[3];
    LoadColour(d, in, p, x, alpha, c);
    if (p.hsl) ToHsl(d, c, c[0], c[1], c[2]);
    for (int i = 0; i < 3; ++i) hn::Store(hn::IfThenElseZero(covered, c[i]), d, values[i] + x);
  }
}

void BandEdgeRow(const kernels::EdgeRows& rows, int width, float shades, float softness,
                 float softness_px, float* out) {
  const D d;
  const auto zero = hn::Zero(d);
  const auto one = hn::Set(d, 1.0f);
  // d(v)/d(pixel) between the neighbours a and b of c, one-sided where one is not usable.
  auto derivative = [&](V va, V ua, V vc, V vb, V ub) {
    const auto use_a = hn::Gt(ua, zero), use_b = hn::Gt(ub, zero);
    const auto span = hn::Add(ua, ub);
    const auto diff = hn::Sub(hn::IfThenElse(use_b, vb, vc), hn::IfThenElse(use_a, va, vc));
    return hn::IfThenElseZero(hn::Gt(span, zero),
                              hn::Div(diff, hn::IfThenElse(hn::Gt(span, zero), span, one)));
  };
  const auto scale = hn::Set(d, softness_px * shades);
  for (int x = 0; x < width; x += int(hn::Lanes(d))) {
    const auto vc = hn::Load(d, rows.value[1] + x);
    const auto dx =
        derivative(hn::LoadU(d, rows.value[1] + x - 1), hn::LoadU(d, rows.usable[1] + x - 1), vc,
                   hn::LoadU(d, rows.value[1] + x + 1), hn::LoadU(d, rows.usable[1] + x + 1));
    const auto dy = derivative(hn::Load(d, rows.value[0] + x), hn::Load(d, rows.usable[0] + x), vc,
                               hn::Load(d, rows.value[2] + x), hn::Load(d, rows.usable[2] + x));
    const auto gradient = hn::Sqrt(hn::Add(hn::Mul(dx, dx), hn::Mul(dy, dy)));
    const auto w = hn::Min(one, hn::Max(hn::Set(d, softness), hn::Mul(scale, gradient)));
    hn::Store(hn::Max(w, hn::Set(d, kernels::kMinEdgeWidth)), d, out + x);
  }
}

void CelRows(const kernels::CelRow& in, float* out_r, float* out_g, float* out_b, int width,
             const kernels::CelParams& p) {
  const D d;
  const auto zero = hn::Zero(d);
  const auto one = hn::Set(d, 1.0f);
  float* const out[3] = {out_r, out_g, out_b};
  for (int x = 0; x < width; x += int(hn::Lanes(d))) {
    const auto alpha = in.a ? hn::Load(d, in.a + x) : one;
    const auto has_alpha = hn::Gt(alpha, zero);
    V c[3];
    if (in.values[0]) {
      for (int i = 0; i < 3; ++i) c[i] = hn::Load(d, in.values[size_t(i)] + x);
    } else {
      LoadColour(d, in, p, x, alpha, c);
    }
    const auto floor_l = hn::Set(d, p.min_lightness);
    if (!p.hsl) {
      for (int i = 0; i < 3; ++i)
        c[i] = hn::Max(Quantize(d, c[i], p.rgb, in.edge[size_t(i)], x), floor_l);
    } else {
      V h = c[0], s = c[1], l = c[2];
      if (!in.values[0]) ToHsl(d, c, h, s, l);
      s = Quantize(d, s, p.saturation, in.edge[1], x);
      l = hn::Max(Quantize(d, l, p.lightness, in.edge[2], x), floor_l);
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
    for (int i = 0; i < 3; ++i) {
      if (p.srgb) c[i] = SrgbDecode(d, c[i]);
      const auto weight = in.albedo[0] ? hn::Load(d, in.albedo[size_t(i)] + x) : alpha;
      hn::Store(hn::IfThenElseZero(has_alpha, hn::Mul(c[i], weight)), d, out[i] + x);
    }
  }
}

// kernels::lightness_row: HSL lightness (max + min) / 2 of colour clamped to [0, 1], in the
// sRGB encoding or linear (Hatch's tone comes from it).
void LightnessRow(const float* r, const float* g, const float* b, int width, bool srgb,
                  float* out) {
  const D d;
  for (int x = 0; x < width; x += int(hn::Lanes(d))) {
    const auto cr = Clamp01(d, hn::Load(d, r + x)), cg = Clamp01(d, hn::Load(d, g + x)),
               cb = Clamp01(d, hn::Load(d, b + x));
    // The curve is increasing: the encoded max and min are the max and min encoded.
    auto M = hn::Max(hn::Max(cr, cg), cb);
    auto m = hn::Min(hn::Min(cr, cg), cb);
    if (srgb) M = SrgbEncode(d, M), m = SrgbEncode(d, m);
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
HWY_EXPORT(CelValuesRow);
HWY_EXPORT(BandEdgeRow);
HWY_EXPORT(LightnessRow);

namespace kernels {

void cel_rows_simd(const CelRow& in, float* out_r, float* out_g, float* out_b, int width,
                   const CelParams& p) {
  HWY_DYNAMIC_DISPATCH(CelRows)(in, out_r, out_g, out_b, width, p);
}

void cel_values_row_simd(const CelRow& in, int width, const CelParams& p,
                         const std::array<float*, 3>& values) {
  HWY_DYNAMIC_DISPATCH(CelValuesRow)(in, width, p, values);
}

void band_edge_row_simd(const EdgeRows& rows, int width, float shades, float softness,
                        float softness_px, float* out) {
  HWY_DYNAMIC_DISPATCH(BandEdgeRow)(rows, width, shades, softness, softness_px, out);
}

float quantize_reference(float c, const CelParams::Quantizer& q, float edge) {
  if (q.shades <= 0) return c;
  const float n = float(q.shades);
  float t = c * n + (q.nearest ? 0.5f : kFloorSlack);

  float level;
  if (edge < 0 && q.softness <= 0.0f) {
    level = std::floor(t);
  } else {
    const float width = edge < 0 ? q.softness : edge;
    float m = std::floor(t + 0.5f);
    float u = std::clamp((t - m) / width + 0.5f, 0.0f, 1.0f);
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

namespace {

// The pixel's colour unpremultiplied, scaled by the gain, clamped to [0, 1] and encoded.
std::array<float, 3> load_colour(const CelRow& in, const CelParams& p, int x, float alpha) {
  const float divisor = alpha > 0 ? alpha : 1.0f;
  std::array<float, 3> c = {in.r[x] / divisor * p.gain, in.g[x] / divisor * p.gain,
                            in.b[x] / divisor * p.gain};
  for (auto& v : c) {
    v = std::clamp(v, 0.0f, 1.0f);
    if (p.srgb) v = srgb_encode(v);
  }
  return c;
}

float edge_at(const CelRow& in, int i, int x) {
  return in.edge[size_t(i)] ? in.edge[size_t(i)][x] : -1.0f;
}

}  // namespace

void cel_values_row_reference(const CelRow& in, int width, const CelParams& p,
                              const std::array<float*, 3>& values) {
  for (int x = 0; x < width; ++x) {
    const float alpha = in.a ? in.a[x] : 1.0f;
    std::array<float, 3> c = load_colour(in, p, x, alpha);
    if (p.hsl) {
      const Hsl hsl = rgb_to_hsl(c[0], c[1], c[2]);
      c = {hsl.h, hsl.s, hsl.l};
    }
    for (int i = 0; i < 3; ++i) values[size_t(i)][x] = alpha > 0 ? c[size_t(i)] : 0.0f;
  }
}

void band_edge_row_reference(const EdgeRows& rows, int width, float shades, float softness,
                             float softness_px, float* out) {
  auto derivative = [](float va, float ua, float vc, float vb, float ub) {
    const float span = ua + ub;
    return span > 0 ? ((ub > 0 ? vb : vc) - (ua > 0 ? va : vc)) / span : 0.0f;
  };
  for (int x = 0; x < width; ++x) {
    const float* v = rows.value[1];
    const float* u = rows.usable[1];
    const float dx = derivative(v[x - 1], u[x - 1], v[x], v[x + 1], u[x + 1]);
    const float dy =
        derivative(rows.value[0][x], rows.usable[0][x], v[x], rows.value[2][x], rows.usable[2][x]);
    const float gradient = std::sqrt(dx * dx + dy * dy);
    const float w = std::min(1.0f, std::max(softness, softness_px * shades * gradient));
    out[x] = std::max(w, kMinEdgeWidth);
  }
}

void cel_rows_reference(const CelRow& in, float* out_r, float* out_g, float* out_b, int width,
                        const CelParams& p) {
  float* const out[3] = {out_r, out_g, out_b};
  for (int x = 0; x < width; ++x) {
    const float alpha = in.a ? in.a[x] : 1.0f;
    if (!(alpha > 0)) {
      out_r[x] = out_g[x] = out_b[x] = 0.0f;
      continue;
    }
    std::array<float, 3> c =
        in.values[0] ? std::array<float, 3>{in.values[0][x], in.values[1][x], in.values[2][x]}
                     : load_colour(in, p, x, alpha);
    if (!p.hsl) {
      for (int i = 0; i < 3; ++i)
        c[size_t(i)] =
            std::max(quantize_reference(c[size_t(i)], p.rgb, edge_at(in, i, x)), p.min_lightness);
    } else {
      Hsl hsl = in.values[0] ? Hsl{c[0], c[1], c[2]} : rgb_to_hsl(c[0], c[1], c[2]);
      hsl.s = quantize_reference(hsl.s, p.saturation, edge_at(in, 1, x));
      hsl.l = std::max(quantize_reference(hsl.l, p.lightness, edge_at(in, 2, x)), p.min_lightness);
      c = hsl_to_rgb(hsl);
    }
    for (int i = 0; i < 3; ++i) {
      const float weight = in.albedo[0] ? in.albedo[size_t(i)][x] : alpha;
      out[i][x] = (p.srgb ? srgb_decode(c[size_t(i)]) : c[size_t(i)]) * weight;
    }
  }
}

}  // namespace kernels

namespace {

class CelShadeNode : public graph::StencilNode {
 public:
  enum Port { kImage, kAlbedo, kAlpha };

  explicit CelShadeNode(const Params& params) {
    const bool nearest = params.string("rounding") == "nearest";
    const float softness = float(params.number("softness"));
    p_.hsl = params.string("mode") == "hsl";
    p_.srgb = params.string("encoding") == "srgb";
    p_.min_lightness = float(params.number("min_lightness"));
    p_.gain = std::exp2(float(params.number("exposure")));
    p_.rgb = {int(params.integer("shades")), nearest, softness};
    p_.saturation = {int(params.integer("shades_s")), nearest, softness};
    p_.lightness = {int(params.integer("shades_l")), nearest, softness};
    softness_px_ = float(params.number("softness_px"));
  }

  InferResult infer(const InferArgs& args) override {
    InferResult result;
    const ImageFormat& in = *args.inputs[kImage];
    rgb_ = {in.channel_index("R"), in.channel_index("G"), in.channel_index("B")};
    image_alpha_ = in.channel_index("A");
    channels_ = in.channels.size();
    albedo_linked_ = args.inputs[kAlbedo].has_value();
    if (albedo_linked_) {
      const ImageFormat& albedo = *args.inputs[kAlbedo];
      albedo_rgb_ = {albedo.channel_index("R"), albedo.channel_index("G"),
                     albedo.channel_index("B")};
    }
    alpha_linked_ = args.inputs[kAlpha].has_value();
    ImageFormat out = in;
    if (alpha_linked_) {
      alpha_channel_ = coverage_channel(*args.inputs[kAlpha], result);
      if (image_alpha_ < 0) out.channels.push_back("A");
    }
    result.outputs.push_back(out);
    return result;
  }

  int halo_px() const override { return softness_px_ > 0 ? 1 : 0; }

  // Works in the input window's coordinates (every input has the same window): the region's
  // rows, and with softness_px the value rows around them, whose gradients set each band
  // edge's width.
  void run_rows(const RunArgs& args, int y0, int y1) const override {
    const Image& image = *args.inputs[kImage];
    Image& out = *args.outputs[0];
    const Region window = image.data_window();
    const Region region = out.data_window();
    const int w = region.width(), ww = window.width(), wh = window.height();
    const int ox = region.x0 - window.x0;
    const bool simd = simd_enabled();
    auto row_of = [&](Port port, int channel, int ly) -> const float* {
      return args.inputs[port]->channels()[size_t(channel)].plane.row(ly);
    };
    auto coverage_row = [&](int ly) -> const float* {
      if (alpha_linked_) return row_of(kAlpha, alpha_channel_, ly);
      return image_alpha_ >= 0 ? row_of(kImage, image_alpha_, ly) : nullptr;
    };
    auto input_row = [&](int ly, int x) {
      kernels::CelRow in;
      in.r = row_of(kImage, rgb_[0], ly) + x;
      in.g = row_of(kImage, rgb_[1], ly) + x;
      in.b = row_of(kImage, rgb_[2], ly) + x;
      const float* a = coverage_row(ly);
      in.a = a ? a + x : nullptr;
      if (albedo_linked_)
        for (int i = 0; i < 3; ++i)
          in.albedo[size_t(i)] = row_of(kAlbedo, albedo_rgb_[size_t(i)], ly) + x;
      return in;
    };

    // softness_px: the values (rgb: R, G, B; hsl: H', S, L) of window rows, three kept at a
    // time, with one padding float each side; `usable` is 1 where a pixel is covered.
    constexpr int kPad = 16;
    const bool by_gradient = softness_px_ > 0;
    // Rows 4 k .. 4 k + 3 of slot k: the three values, then usable; the last row is zeros,
    // for the rows above and below the window.
    Plane values(by_gradient ? ww + 3 * kPad : 1, by_gradient ? 3 * 4 + 1 : 1);
    Plane edges(by_gradient ? w : 1, by_gradient ? 3 : 1);
    std::array<int, 3> slot_row = {-1, -1, -1};
    const float* zeros = values.row(values.height() - 1) + kPad;
    if (by_gradient) std::fill_n(values.row(values.height() - 1), values.width(), 0.0f);
    auto compute_values = [&](int ly) {
      const int slot = ly % 3;
      if (slot_row[size_t(slot)] != ly) {
        slot_row[size_t(slot)] = ly;
        (simd ? kernels::cel_values_row_simd : kernels::cel_values_row_reference)(
            input_row(ly, 0), ww, p_,
            {values.row(slot * 4) + kPad, values.row(slot * 4 + 1) + kPad,
             values.row(slot * 4 + 2) + kPad});
        float* usable = values.row(slot * 4 + 3);
        std::fill_n(usable, values.width(), 0.0f);
        const float* a = coverage_row(ly);
        for (int x = 0; x < ww; ++x) usable[kPad + x] = !a || a[x] > 0 ? 1.0f : 0.0f;
      }
    };

    const std::array<const kernels::CelParams::Quantizer*, 3> quantizers =
        p_.hsl ? std::array{static_cast<const kernels::CelParams::Quantizer*>(nullptr),
                            &p_.saturation, &p_.lightness}
               : std::array{&p_.rgb, &p_.rgb, &p_.rgb};
    auto& channels = out.channels();
    for (int y = y0; y < y1; ++y) {
      const int ly = y - window.y0, oy = y - region.y0;
      kernels::CelRow in = input_row(ly, ox);
      if (by_gradient) {
        for (int i = 0; i < 3; ++i) {
          const kernels::CelParams::Quantizer* q = quantizers[size_t(i)];
          in.edge[size_t(i)] = nullptr;
          if (!q || q->shades <= 0) continue;
          kernels::EdgeRows rows{};
          for (int k = 0; k < 3; ++k) {
            const int ry = ly - 1 + k;
            if (ry >= 0 && ry < wh) {
              const int slot = ry % 3;
              compute_values(ry);
              rows.value[k] = values.row(slot * 4 + i) + kPad + ox;
              rows.usable[k] = values.row(slot * 4 + 3) + kPad + ox;
            } else {
              rows.value[k] = zeros + ox;
              rows.usable[k] = zeros + ox;
            }
          }
          (simd ? kernels::band_edge_row_simd : kernels::band_edge_row_reference)(
              rows, w, float(q->shades), q->softness, softness_px_, edges.row(i));
          in.edge[size_t(i)] = edges.row(i);
        }
        compute_values(ly);
        for (int i = 0; i < 3; ++i) in.values[size_t(i)] = values.row((ly % 3) * 4 + i) + kPad + ox;
      }
      for (size_t c = 0; c < channels_; ++c)
        if (int(c) != rgb_[0] && int(c) != rgb_[1] && int(c) != rgb_[2])
          std::memcpy(channels[c].plane.row(oy), row_of(kImage, int(c), ly) + ox,
                      sizeof(float) * size_t(w));
      if (channels.size() > channels_)  // the coverage as A
        std::memcpy(channels[channels_].plane.row(oy), in.a, sizeof(float) * size_t(w));
      (simd ? kernels::cel_rows_simd : kernels::cel_rows_reference)(
          in, channels[size_t(rgb_[0])].plane.row(oy), channels[size_t(rgb_[1])].plane.row(oy),
          channels[size_t(rgb_[2])].plane.row(oy), w, p_);
    }
  }

 private:
  kernels::CelParams p_;
  float softness_px_ = 0;
  std::array<int, 3> rgb_{}, albedo_rgb_{};
  int image_alpha_ = -1, alpha_channel_ = 0;
  bool albedo_linked_ = false, alpha_linked_ = false;
  size_t channels_ = 0;
};

}  // namespace

const NodeSpec& cel_shade_spec() {
  static const NodeSpec spec{
      "CelShade",
      "hand-drawn",
      "Cel shading by quantization (method.md 2): flat colour bands. hsl mode (the paper's "
      "improved one) bands only saturation and lightness and keeps hue, so texture detail stays.",
      NodeKind::stencil,
      {InputSpec{"image",
                 "The colour to band (premultiplied); needs R, G and B. With albedo linked: the "
                 "light (aovs.light, the paper's Cbright).",
                 false,
                 0,
                 {"R", "G", "B"}},
       InputSpec{"albedo",
                 "Surface colour R,G,B (aovs.albedo): when linked, the output is the banded "
                 "image (the light) times albedo, so textures keep their detail and a white "
                 "surface stays its colour.",
                 true,
                 0,
                 {"R", "G", "B"}},
       InputSpec{"alpha",
                 "Coverage: an image's A, or its one channel (aovs.beauty); default the "
                 "image's A. Added to the output as A when the image has none.",
                 true,
                 0,
                 {}}},
      {OutputSpec{"image", "The banded colour (times albedo), with the image's channels."}},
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
                 "Width of each band edge as a fraction of a band (value units: crisp where "
                 "lightness changes fast, a smear where it changes slowly). softness_px is "
                 "usually what you want.",
                 0.0,
                 1.0,
                 {}},
       ParamSpec{"softness_px",
                 ParamType::number,
                 0.0,
                 "Width of each band edge in pixels, from the gradient of the banded value: 1 "
                 "anti-aliases every edge alike, 0 gives hard steps (or softness).",
                 0.0,
                 16.0,
                 {}},
       ParamSpec{"exposure",
                 ParamType::number,
                 0.0,
                 "Stops applied to the unpremultiplied colour before banding. Values above 1 "
                 "fall in the top band: lower it to keep bright surfaces apart.",
                 -16.0,
                 16.0,
                 {}}},
      [](const NodeSetup& setup) { return std::make_unique<CelShadeNode>(setup.params); }};
  return spec;
}

}  // namespace inkpass::nodes
#endif
