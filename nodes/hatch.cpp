// Hatch: pen-and-ink tone from a Tonal Art Map (method.md §3; the paper's §6, Praun 2001).
// The HSL lightness L of Cbright (the light AOV) picks two neighbouring TAM tones, by the
// paper's Table 1 (its non-monotonic row fixed) or by the TAM's measured tones, and the
// pixel's footprint picks two mip levels: screen space, lod = log2(size / scale_px); UV
// space, lod = log2(max(|dUV/dx|, |dUV/dy|) * size * repeat). Lookups are bilinear with
// wrap-around addressing; out = stroke + (paper - stroke) * tam. threshold mode uses
// Webb 2002's threshold maps instead: continuous tone from one lookup per level. In UV
// space, a covered pixel whose UVs do not vary (no texture coordinates) falls back to the
// screen-space mapping, counted in warning[hatch-no-uv] (issue 15). Object space is a
// triplanar projection (Geiss 2007, GPU Gems 3 ch. 1): UV space on each plane YZ, XZ, XY of
// the rest position Pref, values blended by |n_i|^4 of the normal of dPref/dx x dPref/dy.

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "nodes/hatch.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep
#include <hwy/highway.h>

#include <iterator>
#include <limits>

#include "nodes/hatch_kernels.h"
// After highway.h: it is re-included once per target (FastLog2 for the mip level).
#include "nodes/simd_pow-inl.h"

HWY_BEFORE_NAMESPACE();
namespace inkpass::nodes::HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;
using D = hn::ScalableTag<float>;
using DI = hn::RebindToSigned<D>;
using V = hn::Vec<D>;
using VI = hn::Vec<DI>;

// The texels at i and i + 1 of `base`, as two vectors: one 64-bit gather per pair of floats
// (half the gathered lanes of two 32-bit gathers), split into its even and odd floats.
HWY_INLINE void GatherPairs(const float* base, VI i, V& first, V& second) {
  const D d;
#if HWY_TARGET == HWY_SCALAR
  first = hn::GatherIndex(d, base, i);
  second = hn::GatherIndex(d, base, hn::Add(i, hn::Set(DI(), 1)));
#else
  const hn::Half<DI> dh;
  const hn::Rebind<int64_t, decltype(dh)> d64;
  const auto* pairs = reinterpret_cast<const int64_t*>(base);
  auto gather = [&](auto half) {  // byte offsets: a pair may start at any float
    return hn::BitCast(d, hn::GatherOffset(d64, pairs, hn::ShiftLeft<2>(hn::PromoteTo(d64, half))));
  };
  const auto lo = gather(hn::LowerHalf(dh, i)), hi = gather(hn::UpperHalf(dh, i));
  first = hn::ConcatEven(d, hi, lo);
  second = hn::ConcatOdd(d, hi, lo);
#endif
}

// Bilinear, wrap-around lookup of image `index` at each lane's level (sizes are powers of
// two, so wrapping is a mask), as kernels::sample_wrapped computes it. Packed rows hold
// size + 1 texels, the last a copy of the first, so a texel's right neighbour (wrapped) is
// always the next float.
V Bilinear(const float* base, VI level_offset, VI size, VI image, V u, V v) {
  const D d;
  const DI di;
  const auto x = hn::Sub(u, hn::Set(d, 0.5f)), y = hn::Sub(v, hn::Set(d, 0.5f));
  const auto fx = hn::Floor(x), fy = hn::Floor(y);
  const auto tx = hn::Sub(x, fx), ty = hn::Sub(y, fy);
  const auto mask = hn::Sub(size, hn::Set(di, 1));
  const auto stride = hn::Add(size, hn::Set(di, 1));
  const auto ix = hn::ConvertTo(di, fx), iy = hn::ConvertTo(di, fy);
  const auto x0 = hn::And(ix, mask);
  const auto y0 = hn::And(iy, mask), y1 = hn::And(hn::Add(iy, hn::Set(di, 1)), mask);
  const auto start = hn::Add(level_offset, hn::Mul(image, hn::Mul(size, stride)));
  const auto row0 = hn::Add(start, hn::Mul(y0, stride)), row1 = hn::Add(start, hn::Mul(y1, stride));
  V a, b, c, e;
  GatherPairs(base, hn::Add(row0, x0), a, b);
  GatherPairs(base, hn::Add(row1, x0), c, e);
  const auto top = hn::Add(a, hn::Mul(hn::Sub(b, a), tx));
  const auto bottom = hn::Add(c, hn::Mul(hn::Sub(e, c), tx));
  return hn::Add(top, hn::Mul(hn::Sub(bottom, top), ty));
}

void HatchLookupRow(const kernels::PackedTam& packed, const kernels::LookupRow& row, int width,
                    float* out) {
  const D d;
  const DI di;
  // Sizes are powers of two, so size / finest is exact as a product with 1 / finest.
  const auto inverse_finest = hn::Set(d, 1.0f / float(packed.size[0]));
  const auto last = hn::Set(d, float(packed.levels - 1));
  // A level's size and first texels by compare and select (a handful of levels): cheaper
  // than two gathers.
  auto per_level = [&](const std::vector<int32_t>& table, VI k) {
    auto value = hn::Set(di, table[0]);
    for (int i = 1; i < packed.levels; ++i)
      value = hn::IfThenElse(hn::Eq(k, hn::Set(di, i)), hn::Set(di, table[size_t(i)]), value);
    return value;
  };
  for (int x = 0; x < width; x += int(hn::Lanes(d))) {
    // Levels around lod, counted from the finest (kernels::level_blend).
    const auto lod = hn::Min(hn::Max(hn::Load(d, row.lod + x), hn::Zero(d)), last);
    const auto kf_float = hn::Min(hn::Floor(lod), last);
    const auto at_last = hn::Eq(kf_float, last);
    const auto coarse_weight = hn::IfThenZeroElse(at_last, hn::Sub(lod, kf_float));
    const auto kf = hn::ConvertTo(di, kf_float);
    const auto kc = hn::Min(hn::Add(kf, hn::Set(di, 1)), hn::Set(di, packed.levels - 1));
    const auto u = hn::Load(d, row.u + x), v = hn::Load(d, row.v + x);
    auto at_level = [&](VI k) {
      const auto size = per_level(packed.size, k);
      const auto scale = hn::Mul(hn::ConvertTo(d, size), inverse_finest);
      const auto lu = hn::Mul(u, scale), lv = hn::Mul(v, scale);
      if (row.darkness) {
        const auto offset = per_level(packed.threshold_offset, k);
        const auto threshold =
            Bilinear(packed.thresholds.data(), offset, size, hn::Zero(di), lu, lv);
        const auto step = hn::Add(
            hn::Div(hn::Sub(threshold, hn::Load(d, row.darkness + x)), hn::Set(d, row.softness)),
            hn::Set(d, 0.5f));
        return hn::Min(hn::Max(step, hn::Zero(d)), hn::Set(d, 1.0f));
      }
      const auto offset = per_level(packed.offset, k);
      // Tone -1 (paper) is image 0, tone t is image t + 1, ink is image tones + 1.
      const auto dark_image = hn::Add(hn::LoadU(di, row.dark + x), hn::Set(di, 1));
      const auto light_image = hn::Add(hn::LoadU(di, row.light + x), hn::Set(di, 1));
      const auto dark = Bilinear(packed.texels.data(), offset, size, dark_image, lu, lv);
      const auto light = Bilinear(packed.texels.data(), offset, size, light_image, lu, lv);
      return hn::Add(dark, hn::Mul(hn::Sub(light, dark), hn::Load(d, row.light_weight + x)));
    };
    const auto fine = at_level(kf);
    // Where no lane blends in the coarser level (magnified, or at the coarsest), fine is
    // the result bit for bit: fine + (coarse - fine) * 0.
    if (hn::AllTrue(d, hn::Eq(coarse_weight, hn::Zero(d)))) {
      hn::Store(fine, d, out + x);
      continue;
    }
    const auto coarse = at_level(kc);
    hn::Store(hn::Add(fine, hn::Mul(hn::Sub(coarse, fine), coarse_weight)), d, out + x);
  }
}

// kernels::hatch_setup_row_reference, a vector of pixels at a time.
kernels::SetupCounts HatchSetupRow(const kernels::SetupRow& row, int width,
                                   const kernels::SetupOut& out) {
  kernels::SetupCounts counts;
  const D d;
  const DI di;
  const size_t lanes = hn::Lanes(d);
  const auto zero = hn::Zero(d), one = hn::Set(d, 1.0f), half = hn::Set(d, 0.5f);
  const auto repeat = hn::Set(d, row.repeat), finest = hn::Set(d, row.finest);
  const auto cos_r = hn::Set(d, row.cos_r), sin_r = hn::Set(d, row.sin_r);
  const auto scale_px = hn::Set(d, row.scale_px);
  const auto screen_v = hn::Set(d, (float(row.y) + 0.5f) * row.finest / row.scale_px);
  const auto screen_lod = hn::Set(d, kernels::footprint_lod(row.finest / row.scale_px));
  const bool uv_space = row.u != nullptr;
  const int tones = row.tone_means ? int(row.tone_means->size()) : 0;
  for (int x = 0; x < width; x += int(lanes)) {
    auto tu = hn::Div(hn::Mul(hn::Add(hn::Iota(d, float(row.x0 + x)), half), finest), scale_px);
    auto tv = screen_v;
    auto lod = screen_lod;
    auto paper = zero;
    if (uv_space) {
      const auto covered =
          row.alpha ? hn::Gt(hn::LoadU(d, row.alpha + x), zero) : hn::Eq(zero, zero);
      V footprint;
      hn::Mask<D> varies;
      if (row.dudx) {
        const auto dudx = hn::LoadU(d, row.dudx + x), dudy = hn::LoadU(d, row.dudy + x);
        const auto dvdx = hn::LoadU(d, row.dvdx + x), dvdy = hn::LoadU(d, row.dvdy + x);
        auto length = [&](V a, V b) { return hn::Sqrt(hn::Add(hn::Mul(a, a), hn::Mul(b, b))); };
        footprint = hn::Max(length(dudx, dvdx), length(dudy, dvdy));
        varies = hn::Or(hn::Or(hn::Ne(dudx, zero), hn::Ne(dudy, zero)),
                        hn::Or(hn::Ne(dvdx, zero), hn::Ne(dvdy, zero)));
      } else {
        footprint = hn::LoadU(d, row.footprint + x);
        varies = hn::Ne(footprint, zero);
      }
      const auto in_row = hn::FirstN(d, size_t(width - x));
      counts.covered += int(hn::CountTrue(d, hn::And(covered, in_row)));
      counts.without_uv += int(hn::CountTrue(d, hn::And(hn::AndNot(varies, covered), in_row)));
      const auto uv = hn::And(covered, varies);
      const auto texels = hn::Mul(hn::Mul(footprint, repeat), finest);
      // log2 of a normal float at most FLT_MAX (FastLog2's range): an infinite footprint picks the
      // coarsest level either way, and the lookups clamp lod to it.
      const auto uv_lod =
          hn::Max(zero, FastLog2(d, hn::Min(hn::Max(texels, hn::Set(d, 1e-6f)),
                                            hn::Set(d, std::numeric_limits<float>::max()))));
      tu = hn::IfThenElse(uv, hn::Mul(hn::Mul(hn::LoadU(d, row.u + x), repeat), finest), tu);
      tv = hn::IfThenElse(uv, hn::Mul(hn::Mul(hn::LoadU(d, row.v + x), repeat), finest), tv);
      lod = hn::IfThenElse(uv, uv_lod, lod);
      if (row.no_uv_paper) paper = hn::IfThenZeroElse(covered, one);
    }
    hn::Store(hn::Sub(hn::Mul(cos_r, tu), hn::Mul(sin_r, tv)), d, out.u + x);
    hn::Store(hn::Add(hn::Mul(sin_r, tu), hn::Mul(cos_r, tv)), d, out.v + x);
    hn::Store(lod, d, out.lod + x);
    hn::Store(paper, d, out.paper + x);

    const auto lightness = hn::LoadU(d, row.lightness + x);
    if (row.table == kernels::ToneTable::threshold) {
      hn::Store(hn::Sub(one, lightness), d, out.darkness + x);
      continue;
    }
    // The first table row (paper) or tone (measured) that holds L: rows are tried from the
    // last to the first, each later match replacing the one before. NaN matches none and
    // keeps the reference's fallback.
    // std::clamp keeps a NaN, which then matches no row; Max would make it 0.
    const auto l =
        hn::IfThenElse(hn::IsNaN(lightness), lightness, hn::Min(hn::Max(lightness, zero), one));
    VI dark, light;
    V weight;
    if (row.table == kernels::ToneTable::paper) {
      dark = hn::Zero(di);
      light = hn::Set(di, -1);
      auto from = zero, to = one;
      auto matched = hn::Ne(zero, zero);
      for (int i = int(std::size(kernels::kPaperTable)) - 1; i >= 0; --i) {
        const kernels::PaperTableRow& r = kernels::kPaperTable[i];
        const auto m = hn::Le(l, hn::Set(d, r.to));
        const auto mi = hn::RebindMask(di, m);
        dark = hn::IfThenElse(mi, hn::Set(di, r.dark), dark);
        light = hn::IfThenElse(mi, hn::Set(di, r.light), light);
        from = hn::IfThenElse(m, hn::Set(d, r.from), from);
        to = hn::IfThenElse(m, hn::Set(d, r.to), to);
        matched = hn::Or(matched, m);
      }
      weight = hn::IfThenElse(matched, hn::Div(hn::Sub(l, from), hn::Sub(to, from)), one);
    } else {
      const auto darkness = hn::Sub(one, l);
      const std::vector<float>& means = *row.tone_means;
      dark = hn::Set(di, tones);
      auto darker = zero, lighter = zero;
      auto matched = hn::Ne(zero, zero);
      for (int j = tones; j >= 0; --j) {
        const float mean_j = j >= tones ? 1.0f : means[size_t(j)];
        const float mean_before = j == 0 ? 0.0f : means[size_t(j - 1)];
        const auto m = hn::Le(darkness, hn::Set(d, mean_j));
        dark = hn::IfThenElse(hn::RebindMask(di, m), hn::Set(di, j), dark);
        darker = hn::IfThenElse(m, hn::Set(d, mean_j), darker);
        lighter = hn::IfThenElse(m, hn::Set(d, mean_before), lighter);
        matched = hn::Or(matched, m);
      }
      light = hn::Sub(dark, hn::Set(di, 1));
      weight =
          hn::IfThenElseZero(matched, hn::Div(hn::Sub(darker, darkness), hn::Sub(darker, lighter)));
    }
    hn::StoreU(dark, di, out.dark + x);
    hn::StoreU(light, di, out.light + x);
    hn::Store(weight, d, out.light_weight + x);
  }
  return counts;
}

void HatchShadeRow(const float* value, const float* paper_mask, int width,
                   const std::array<float, 4>& stroke, const std::array<float, 4>& paper,
                   float* const rgba[4]) {
  const D d;
  const auto one = hn::Set(d, 1.0f);
  for (int x = 0; x < width; x += int(hn::Lanes(d))) {
    const auto t = hn::IfThenElse(hn::Gt(hn::Load(d, paper_mask + x), hn::Zero(d)), one,
                                  hn::Load(d, value + x));
    for (int k = 0; k < 3; ++k) {
      const auto s = hn::Set(d, stroke[size_t(k)]);
      hn::Store(hn::Add(s, hn::Mul(hn::Set(d, paper[size_t(k)] - stroke[size_t(k)]), t)), d,
                rgba[k] + x);
    }
    hn::Store(one, d, rgba[3] + x);
  }
}

}  // namespace inkpass::nodes::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>

#include "core/simd.h"
#include "io/image_io.h"
#include "nodes/cel_kernels.h"
#include "nodes/hatch_kernels.h"
#include "nodes/node_support.h"
#include "tam/folder.h"

namespace inkpass::nodes {

namespace kernels {

ToneBlend paper_tone_blend(float l) {
  l = std::clamp(l, 0.0f, 1.0f);
  for (const PaperTableRow& row : kPaperTable)
    if (l <= row.to) return {row.dark, row.light, (l - row.from) / (row.to - row.from)};
  return {0, -1, 1.0f};
}

std::vector<float> measured_tone_means(const tam::Tam& tam) {
  std::vector<float> means;
  for (const auto& levels : tam.measured_tone) {
    double sum = 0;
    for (double m : levels) sum += m;
    means.push_back(float(sum / double(levels.size())));
  }
  return means;
}

ToneBlend measured_tone_blend(const std::vector<float>& means, float l) {
  const float darkness = 1.0f - std::clamp(l, 0.0f, 1.0f);
  const int tones = int(means.size());
  auto mean = [&](int t) { return t < 0 ? 0.0f : t >= tones ? 1.0f : means[size_t(t)]; };
  for (int t = -1; t < tones; ++t) {
    float lighter = mean(t), darker = mean(t + 1);
    if (darkness <= darker) return {t + 1, t, (darker - darkness) / (darker - lighter)};
  }
  return {tones, tones - 1, 0.0f};
}

float sample_wrapped(const Plane& image, float u, float v) {
  const int w = image.width(), h = image.height();
  const float x = u - 0.5f, y = v - 0.5f;
  const float fx = std::floor(x), fy = std::floor(y);
  const float tx = x - fx, ty = y - fy;
  auto wrap = [](int i, int n) { return ((i % n) + n) % n; };
  const int x0 = wrap(int(fx), w), x1 = wrap(int(fx) + 1, w);
  const int y0 = wrap(int(fy), h), y1 = wrap(int(fy) + 1, h);
  const float top = image.at(x0, y0) + (image.at(x1, y0) - image.at(x0, y0)) * tx;
  const float bottom = image.at(x0, y1) + (image.at(x1, y1) - image.at(x0, y1)) * tx;
  return top + (bottom - top) * ty;
}

float footprint_lod(float texels_per_pixel) {
  return std::max(0.0f, std::log2(std::max(texels_per_pixel, 1e-6f)));
}

namespace {

// The two level indices (into tam.images[t], coarse to fine) around lod, and the weight of
// the coarser one.
struct LevelBlend {
  int fine, coarse;
  float coarse_weight;
};

LevelBlend level_blend(const tam::Tam& tam, float lod) {
  const int finest = tam.levels() - 1;
  lod = std::clamp(lod, 0.0f, float(finest));
  const int k = std::min(int(lod), finest);
  const int fine = finest - k;
  const int coarse = std::max(0, fine - 1);
  return {fine, coarse, fine == coarse ? 0.0f : lod - float(k)};
}

float image_value(const tam::Tam& tam, int tone, int level, float u, float v) {
  if (tone < 0) return 1.0f;
  if (tone >= tam.tones()) return 0.0f;
  const float scale = float(tam.size(level)) / float(tam.size(tam.levels() - 1));
  return sample_wrapped(tam.images[size_t(tone)][size_t(level)], u * scale, v * scale);
}

}  // namespace

float hatch_value(const tam::Tam& tam, const ToneBlend& blend, float u, float v, float lod) {
  const LevelBlend lv = level_blend(tam, lod);
  auto at_level = [&](int level) {
    float dark = image_value(tam, blend.dark, level, u, v);
    float light = blend.light == blend.dark ? dark : image_value(tam, blend.light, level, u, v);
    return dark + (light - dark) * blend.light_weight;
  };
  const float fine = at_level(lv.fine);
  return lv.coarse_weight > 0 ? fine + (at_level(lv.coarse) - fine) * lv.coarse_weight : fine;
}

float threshold_value(const tam::Tam& tam, float darkness, float u, float v, float lod,
                      float softness) {
  const LevelBlend lv = level_blend(tam, lod);
  auto at_level = [&](int level) {
    const float scale = float(tam.size(level)) / float(tam.size(tam.levels() - 1));
    const float threshold = sample_wrapped(tam.threshold[size_t(level)], u * scale, v * scale);
    // Ink where the texel turned on at or below the wanted darkness.
    return std::clamp((threshold - darkness) / softness + 0.5f, 0.0f, 1.0f);
  };
  const float fine = at_level(lv.fine);
  return lv.coarse_weight > 0 ? fine + (at_level(lv.coarse) - fine) * lv.coarse_weight : fine;
}

HWY_EXPORT(HatchLookupRow);
HWY_EXPORT(HatchSetupRow);
HWY_EXPORT(HatchShadeRow);

PackedTam pack_tam(const tam::Tam& tam) {
  PackedTam packed;
  packed.levels = tam.levels();
  packed.tones = tam.tones();
  for (int k = 0; k < tam.levels(); ++k) {
    const int level = tam.levels() - 1 - k;  // finest first
    const int size = tam.size(level);
    // Rows of size + 1 texels: the last repeats the first, so the lookup reads a texel and
    // its wrapped right neighbour as one pair (Bilinear).
    const size_t area = size_t(size) * size_t(size + 1);
    auto add_rows = [size](std::vector<float>& to, const Plane& image) {
      for (int y = 0; y < size; ++y) {
        to.insert(to.end(), image.row(y), image.row(y) + size);
        to.push_back(image.row(y)[0]);
      }
    };
    packed.size.push_back(size);
    packed.offset.push_back(int32_t(packed.texels.size()));
    packed.texels.insert(packed.texels.end(), area, 1.0f);  // blank paper
    for (int t = 0; t < tam.tones(); ++t)
      add_rows(packed.texels, tam.images[size_t(t)][size_t(level)]);
    packed.texels.insert(packed.texels.end(), area, 0.0f);  // solid ink
    packed.threshold_offset.push_back(int32_t(packed.thresholds.size()));
    if (size_t(level) < tam.threshold.size()) {
      add_rows(packed.thresholds, tam.threshold[size_t(level)]);
    } else {
      packed.thresholds.insert(packed.thresholds.end(), area, 1.0f);
    }
  }
  return packed;
}

void hatch_lookup_row_simd(const PackedTam& packed, const LookupRow& row, int width, float* out) {
  HWY_DYNAMIC_DISPATCH(HatchLookupRow)(packed, row, width, out);
}

SetupCounts hatch_setup_row_simd(const SetupRow& row, int width, const SetupOut& out) {
  return HWY_DYNAMIC_DISPATCH(HatchSetupRow)(row, width, out);
}

SetupCounts hatch_setup_row_reference(const SetupRow& row, int width, const SetupOut& out) {
  auto length = [](float a, float b) { return std::sqrt(a * a + b * b); };
  SetupCounts counts;
  for (int x = 0; x < width; ++x) {
    const bool covered = !row.alpha || row.alpha[x] > 0;
    const bool varies = row.u && (row.dudx ? row.dudx[x] != 0 || row.dudy[x] != 0 ||
                                                 row.dvdx[x] != 0 || row.dvdy[x] != 0
                                           : row.footprint[x] != 0);
    if (row.u && covered) {
      ++counts.covered;
      if (!varies) ++counts.without_uv;
    }
    const bool uv = row.u && covered && varies;
    out.paper[x] = row.u && !covered && row.no_uv_paper ? 1.0f : 0.0f;
    float tu, tv, lod;
    if (uv) {
      tu = row.u[x] * row.repeat * row.finest;
      tv = row.v[x] * row.repeat * row.finest;
      const float footprint =
          row.dudx ? std::max(length(row.dudx[x], row.dvdx[x]), length(row.dudy[x], row.dvdy[x]))
                   : row.footprint[x];
      lod = footprint_lod(footprint * row.repeat * row.finest);
    } else {
      tu = (float(row.x0 + x) + 0.5f) * row.finest / row.scale_px;
      tv = (float(row.y) + 0.5f) * row.finest / row.scale_px;
      lod = footprint_lod(row.finest / row.scale_px);
    }
    out.u[x] = row.cos_r * tu - row.sin_r * tv;
    out.v[x] = row.sin_r * tu + row.cos_r * tv;
    out.lod[x] = lod;
    if (row.table == ToneTable::threshold) {
      out.darkness[x] = 1.0f - row.lightness[x];
      continue;
    }
    const ToneBlend blend = row.table == ToneTable::paper
                                ? paper_tone_blend(row.lightness[x])
                                : measured_tone_blend(*row.tone_means, row.lightness[x]);
    out.dark[x] = blend.dark;
    out.light[x] = blend.light;
    out.light_weight[x] = blend.light_weight;
  }
  return counts;
}

void hatch_shade_row_simd(const float* value, const float* paper_mask, int width,
                          const std::array<float, 4>& stroke, const std::array<float, 4>& paper,
                          float* const rgba[4]) {
  HWY_DYNAMIC_DISPATCH(HatchShadeRow)(value, paper_mask, width, stroke, paper, rgba);
}

void hatch_shade_row_reference(const float* value, const float* paper_mask, int width,
                               const std::array<float, 4>& stroke,
                               const std::array<float, 4>& paper, float* const rgba[4]) {
  for (int x = 0; x < width; ++x) {
    const float t = paper_mask[x] > 0 ? 1.0f : value[x];
    for (int k = 0; k < 3; ++k)
      rgba[k][x] = stroke[size_t(k)] + (paper[size_t(k)] - stroke[size_t(k)]) * t;
    rgba[3][x] = 1.0f;
  }
}

void hatch_lookup_row_reference(const tam::Tam& tam, const LookupRow& row, int width, float* out) {
  for (int x = 0; x < width; ++x) {
    out[x] =
        row.darkness
            ? threshold_value(tam, row.darkness[x], row.u[x], row.v[x], row.lod[x], row.softness)
            : hatch_value(tam, ToneBlend{row.dark[x], row.light[x], row.light_weight[x]}, row.u[x],
                          row.v[x], row.lod[x]);
  }
}

}  // namespace kernels

namespace {

enum Port { kLight, kUv, kUvd, kAlpha, kPref };
enum Tally { kTallyCovered, kTallyWithoutUv };

int64_t manifest_stamp(const std::string& dir) {
  std::error_code ec;
  auto time = std::filesystem::last_write_time(std::filesystem::path(dir) / "tam.json", ec);
  return ec ? 0 : int64_t(time.time_since_epoch().count());
}

// A TAM from the files `inkpass tam` wrote (tam/folder.h), loaded once per folder and
// manifest time.
std::shared_ptr<const tam::Tam> load_tam_dir(const std::string& dir) {
  static std::mutex mutex;
  static std::map<std::pair<std::string, int64_t>, std::shared_ptr<const tam::Tam>> loaded;
  const auto key = std::pair{dir, manifest_stamp(dir)};
  std::lock_guard lock(mutex);
  if (auto it = loaded.find(key); it != loaded.end()) return it->second;
  auto tam = std::make_shared<const tam::Tam>(tam::read_tam_folder(dir));
  loaded[key] = tam;
  return tam;
}

class HatchNode : public graph::StencilNode {
 public:
  HatchNode(const Params& p, std::string tam_dir)
      : uv_space_(p.string("space") == "uv"),
        object_space_(p.string("space") == "object"),
        scale_px_(float(p.number("scale_px"))),
        repeat_(float(p.number("repeat"))),
        rotation_(float(p.number("rotation_deg") * M_PI / 180.0)),
        table_(p.string("tone_table") == "paper"      ? kernels::ToneTable::paper
               : p.string("tone_table") == "measured" ? kernels::ToneTable::measured
                                                      : kernels::ToneTable::threshold),
        srgb_(p.string("encoding") == "srgb"),
        no_uv_paper_(p.string("no_uv") == "paper"),
        stroke_(p.color("stroke_color")),
        paper_(p.color("paper_color")),
        tam_json_(nlohmann::json::parse(p.json("tam").dump())),
        tam_dir_(std::move(tam_dir)) {}

  InferResult infer(const InferArgs& args) override {
    InferResult result;
    for (size_t i = 0; i < args.inputs.size(); ++i) linked_[i] = args.inputs[i].has_value();
    const ImageFormat& light = *args.inputs[kLight];
    light_rgb_ = {light.channel_index("R"), light.channel_index("G"), light.channel_index("B")};
    if (uv_space_ && !linked_[kUv])
      result.problems.push_back(NodeProblem{"input-missing", "space 'uv' needs the uv input",
                                            "space", "uv", "link it to aovs.uv"});
    if (object_space_ && !linked_[kPref])
      result.problems.push_back(
          NodeProblem{"input-missing", "space 'object' needs the pref input", "space", "pref",
                      "link it to aovs.pref (inkpass render --aovs default,pref writes it)"});
    if (linked_[kAlpha]) alpha_channel_ = coverage_channel(*args.inputs[kAlpha], result);
    // What validation needs of the TAM, without generating one (prepare() does that): a
    // folder is read (small files, checked whole), generation parameters only parsed.
    int tones = 0;
    bool has_thresholds = true;  // generated TAMs have one per level
    try {
      if (tam_dir_.empty()) {
        params_ = tam::tam_params_from_json(tam_json_);
        tones = params_.tones;
      } else {
        tam_ = load_tam_dir(tam_dir_);
        params_ = tam_->params;
        tones = tam_->tones();
        has_thresholds = int(tam_->threshold.size()) == tam_->levels();
      }
    } catch (const Failure& f) {
      const Diagnostic& d = f.diagnostic();
      result.problems.push_back(NodeProblem{d.code,
                                            (tam_dir_.empty() ? "tam: " : "tam_dir: ") +
                                                (d.where.file.empty() ? "" : d.where.file + ": ") +
                                                d.message,
                                            tam_dir_.empty() ? "tam" : "tam_dir",
                                            {},
                                            d.hint,
                                            f.exit_code()});
      return result;
    }
    if (table_ == kernels::ToneTable::threshold && !has_thresholds)
      result.problems.push_back(NodeProblem{"param-range",
                                            "tone_table 'threshold' needs the TAM's threshold maps",
                                            "tone_table",
                                            {},
                                            "the folder's tam.json lists none"});
    if (table_ == kernels::ToneTable::paper && tones != 6)
      result.problems.push_back(
          NodeProblem{"param-range",
                      "tone_table 'paper' is the paper's Table 1 for 6 tones; this TAM has " +
                          std::to_string(tones),
                      "tone_table",
                      {},
                      "use \"tone_table\": \"measured\""});
    result.outputs.push_back(ImageFormat{light.width, light.height, {"R", "G", "B", "A"}});
    return result;
  }

  // Generates (or takes from the TAM cache) the TAM and packs it for the SIMD lookup: the
  // expensive part, which validation never pays.
  void prepare() override {
    if (!tam_) tam_ = tam::cached_tam(params_);
    packed_ = std::make_shared<const kernels::PackedTam>(kernels::pack_tam(*tam_));
    tone_means_ = kernels::measured_tone_means(*tam_);
  }

  void hash_extra(Hasher& h) const override {
    h.value(tam::tam_params_hash(params_)).text(tam_dir_);
    if (!tam_dir_.empty()) h.value(manifest_stamp(tam_dir_));
  }
  int halo_px() const override { return 1; }

  // Inputs are read in their window's coordinates (lx, ly), the output in its region's
  // (x, y - region.y0); screen-space strokes follow display coordinates.
  void run_rows(const RunArgs& args, int y0, int y1) const override {
    const Image& light = *args.inputs[kLight];
    Image& out = *args.outputs[0];
    const Region window = light.data_window(), region = out.data_window();
    const int ww = window.width(), wh = window.height();
    const int w = region.width(), ox = region.x0 - window.x0;
    const bool simd = simd_enabled();
    // Per row: the light's lightness, the lookups' inputs (kernels::SetupRow), the lookups,
    // then the colour; each a SIMD row kernel or its reference.
    Plane rows(w, 9);  // u, v, lod, weight, darkness, value, paper, lightness, footprint
    std::vector<int32_t> dark(size_t(padded_width(w))), light_tone(size_t(padded_width(w)));
    const kernels::SetupOut setup_out{dark.data(), light_tone.data(), rows.row(3), rows.row(4),
                                      rows.row(0), rows.row(1),       rows.row(2), rows.row(6)};
    const bool threshold = table_ == kernels::ToneTable::threshold;
    const kernels::LookupRow lookup{
        dark.data(), light_tone.data(), rows.row(3), threshold ? rows.row(4) : nullptr,
        rows.row(0), rows.row(1),       rows.row(2), 0.04f};
    kernels::SetupRow setup;
    setup.repeat = repeat_;
    setup.finest = float(tam_->size(tam_->levels() - 1));
    setup.scale_px = scale_px_;
    setup.cos_r = std::cos(rotation_);
    setup.sin_r = std::sin(rotation_);
    setup.no_uv_paper = no_uv_paper_;
    setup.table = table_;
    setup.tone_means = &tone_means_;
    setup.x0 = region.x0;
    setup.lightness = rows.row(7);
    auto& channels = out.channels();
    int64_t covered = 0, without_uv = 0;
    Plane triplanar(object_space_ ? w : 1, object_space_ ? kTriplanarRows : 1);
    for (int y = y0; y < y1; ++y) {
      const int ly = y - window.y0;
      auto input_row = [&](int port, int channel) {
        return args.inputs[size_t(port)]->channels()[size_t(channel)].plane.row(ly) + ox;
      };
      (simd ? kernels::lightness_row_simd : kernels::lightness_row_reference)(
          light_channel(light, 0).row(ly) + ox, light_channel(light, 1).row(ly) + ox,
          light_channel(light, 2).row(ly) + ox, w, srgb_, rows.row(7));
      setup.y = y;
      setup.alpha = linked_[kAlpha] ? input_row(kAlpha, alpha_channel_) : nullptr;
      if (uv_space_) {
        setup.u = input_row(kUv, 0);
        setup.v = input_row(kUv, 1);
        if (linked_[kUvd]) {
          setup.dudx = input_row(kUvd, 0);
          setup.dudy = input_row(kUvd, 1);
          setup.dvdx = input_row(kUvd, 2);
          setup.dvdy = input_row(kUvd, 3);
        } else {
          for (int x = 0; x < w; ++x) rows.at(x, 8) = footprint(args, x + ox, ly, ww, wh);
          setup.footprint = rows.row(8);
        }
      }
      auto setup_and_look_up = [&](float* value) {
        const kernels::SetupCounts counts =
            (simd ? kernels::hatch_setup_row_simd : kernels::hatch_setup_row_reference)(setup, w,
                                                                                        setup_out);
        if (simd) {
          kernels::hatch_lookup_row_simd(*packed_, lookup, w, value);
        } else {
          kernels::hatch_lookup_row_reference(*tam_, lookup, w, value);
        }
        return counts;
      };
      if (object_space_) {
        triplanar_row(args, setup, ox, ly, ww, wh, w, triplanar, setup_and_look_up, rows.row(5));
      } else {
        const kernels::SetupCounts counts = setup_and_look_up(rows.row(5));
        covered += counts.covered;
        without_uv += counts.without_uv;
      }
      const int oy = y - region.y0;
      float* const rgba[4] = {channels[0].plane.row(oy), channels[1].plane.row(oy),
                              channels[2].plane.row(oy), channels[3].plane.row(oy)};
      (simd ? kernels::hatch_shade_row_simd : kernels::hatch_shade_row_reference)(
          rows.row(5), rows.row(6), w, stroke_, paper_, rgba);
    }
    if (args.tallies) {
      args.tallies[kTallyCovered] += covered;
      args.tallies[kTallyWithoutUv] += without_uv;
    }
  }

  // UV space: covered pixels whose UVs do not vary were hatched in screen space; say so, once
  // for the region, with how many.
  void finish_rows(const RunArgs& args) const override {
    if (!args.tallies || !args.warnings) return;
    const int64_t covered = args.tallies[kTallyCovered], without = args.tallies[kTallyWithoutUv];
    if (without == 0) return;
    char share[32];
    std::snprintf(share, sizeof share, "%.1f%%", 100.0 * double(without) / double(covered));
    args.warnings->push_back(NodeProblem{
        "hatch-no-uv",
        std::to_string(without) + " of " + std::to_string(covered) + " covered pixels (" + share +
            ") have no texture coordinates (UVs that do not vary: a mesh without UVs?); they "
            "are hatched in screen space",
        "space",
        {},
        "give the meshes UVs, or use \"space\": \"screen\""});
  }

 private:
  bool uv_space_, object_space_;
  float scale_px_, repeat_, rotation_;
  kernels::ToneTable table_;
  std::vector<float> tone_means_;  // per tone, over levels: the measured table's breakpoints
  bool srgb_, no_uv_paper_;
  std::array<float, 4> stroke_, paper_;
  nlohmann::json tam_json_;
  std::string tam_dir_;    // absolute; empty: generate from tam_json_
  tam::TamParams params_;  // the TAM's: parsed from `tam`, or the folder's
  std::shared_ptr<const tam::Tam> tam_;
  std::shared_ptr<const kernels::PackedTam> packed_;
  std::array<bool, 5> linked_{};
  int alpha_channel_ = 0;
  std::array<int, 3> light_rgb_{};

  const Plane& light_channel(const Image& light, int k) const {
    return light.channels()[size_t(light_rgb_[size_t(k)])].plane;
  }

  // Object space: rows of triplanar scratch, the rest position's derivatives in x and y per
  // axis (6), the three blend weights, and the value of one plane.
  static constexpr int kTriplanarRows = 6 + 3 + 1;

  // Triplanar projection of the TAM (Hatch in object space): each of the planes YZ, XZ, XY of
  // the rest position (Pref) is hatched as a UV space with its derivatives, and the three
  // values are blended by weights |n_i|^4 / sum |n_j|^4 of the rest-space normal
  // n = dPref/dx x dPref/dy, so strokes stick to each object as it moves. dPref comes from
  // central differences between covered neighbours, as the UV footprint without uvd does.
  template <class LookUp>
  void triplanar_row(const RunArgs& args, kernels::SetupRow& setup, int ox, int ly, int ww, int wh,
                     int w, Plane& scratch, LookUp&& look_up, float* value) const {
    const auto& pref = args.inputs[kPref]->channels();
    const Plane* alpha =
        linked_[kAlpha] ? &args.inputs[kAlpha]->channels()[size_t(alpha_channel_)].plane : nullptr;
    auto usable = [&](int px, int py) {
      return px >= 0 && py >= 0 && px < ww && py < wh && (!alpha || alpha->at(px, py) > 0);
    };
    auto derivative = [&](int x, int dx, int dy, int axis) {
      const Plane& p = pref[size_t(axis)].plane;
      int ax = x - dx, ay = ly - dy, bx = x + dx, by = ly + dy;
      float span = 2;
      if (!usable(ax, ay)) ax = x, ay = ly, span = 1;
      if (!usable(bx, by)) bx = x, by = ly, span = span - 1;
      return span > 0 ? (p.at(bx, by) - p.at(ax, ay)) / span : 0.0f;
    };
    // dPref/dx of axis a in row a, dPref/dy in row 3 + a: once per pixel, for the weights
    // and for each plane's UV derivatives.
    float* weight[3] = {scratch.row(6), scratch.row(7), scratch.row(8)};
    for (int x = 0; x < w; ++x) {
      float ddx[3], ddy[3];
      for (int a = 0; a < 3; ++a) {
        scratch.at(x, a) = ddx[a] = derivative(x + ox, 1, 0, a);
        scratch.at(x, 3 + a) = ddy[a] = derivative(x + ox, 0, 1, a);
      }
      const float n[3] = {ddx[1] * ddy[2] - ddx[2] * ddy[1], ddx[2] * ddy[0] - ddx[0] * ddy[2],
                          ddx[0] * ddy[1] - ddx[1] * ddy[0]};
      float total = 0, w4[3];
      for (int a = 0; a < 3; ++a) total += w4[a] = n[a] * n[a] * n[a] * n[a];
      for (int a = 0; a < 3; ++a)
        weight[a][x] = total > 0 && std::isfinite(total) ? w4[a] / total : 1.0f / 3.0f;
    }
    std::fill_n(value, w, 0.0f);
    float* plane_value = scratch.row(9);
    static constexpr int kAxes[3][2] = {{1, 2}, {0, 2}, {0, 1}};  // the plane normal to axis i
    for (int i = 0; i < 3; ++i) {
      const int a = kAxes[i][0], b = kAxes[i][1];
      setup.u = pref[size_t(a)].plane.row(ly) + ox;
      setup.v = pref[size_t(b)].plane.row(ly) + ox;
      setup.dudx = scratch.row(a);
      setup.dudy = scratch.row(3 + a);
      setup.dvdx = scratch.row(b);
      setup.dvdy = scratch.row(3 + b);
      look_up(plane_value);
      for (int x = 0; x < w; ++x) value[x] += weight[i][x] * plane_value[x];
    }
  }

  // |(a, b)| without std::hypot's care for overflow (Hatch 63.6 to 56.9 ms at 1080p): UV
  // steps are far below 1e19, and a square that overflows gives an infinite footprint,
  // which only picks the coarsest level, as any huge footprint does. The setup kernels
  // compute the same from the uvd input.
  static float length(float a, float b) { return std::sqrt(a * a + b * b); }

  // Without the uvd input: max(|dUV/dx|, |dUV/dy|) from central differences of UV between
  // covered neighbours (one-sided at edges; finite differences break at silhouettes, which is
  // why the renderer writes derivatives).
  float footprint(const RunArgs& args, int x, int y, int w, int h) const {
    const Plane& u = args.inputs[kUv]->channels()[0].plane;
    const Plane& v = args.inputs[kUv]->channels()[1].plane;
    const Plane* alpha =
        linked_[kAlpha] ? &args.inputs[kAlpha]->channels()[size_t(alpha_channel_)].plane : nullptr;
    auto usable = [&](int px, int py) {
      return px >= 0 && py >= 0 && px < w && py < h && (!alpha || alpha->at(px, py) > 0);
    };
    auto derivative = [&](int dx, int dy) {
      int ax = x - dx, ay = y - dy, bx = x + dx, by = y + dy;
      float span = 2;
      if (!usable(ax, ay)) ax = x, ay = y, span = 1;
      if (!usable(bx, by)) bx = x, by = y, span = span - 1;
      if (span <= 0) return 0.0f;
      return length(u.at(bx, by) - u.at(ax, ay), v.at(bx, by) - v.at(ax, ay)) / span;
    };
    return std::max(derivative(1, 0), derivative(0, 1));
  }
};

}  // namespace

const NodeSpec& hatch_spec() {
  static const NodeSpec spec{
      "Hatch",
      "hand-drawn",
      "Pen-and-ink tone from a Tonal Art Map (method.md 3): the lightness of the light AOV picks "
      "two TAM tones, the pixel's footprint two mip levels. space uv makes the strokes stick to "
      "the surface; covered pixels whose UVs do not vary (a mesh without UVs) are hatched in "
      "screen space, with a warning[hatch-no-uv] giving their count. Output: paper 1 to ink 0 "
      "as a colour, to Multiply with the shading.",
      NodeKind::stencil,
      {InputSpec{"light",
                 "Cbright (the light AOV), R,G,B: its HSL lightness sets the tone.",
                 false,
                 0,
                 {"R", "G", "B"}},
       InputSpec{"uv", "Texture coordinates U,V (for space uv).", true, 2, {}},
       InputSpec{"uvd",
                 "UV derivatives dUdx,dUdy,dVdx,dVdy (space uv; else finite differences of uv).",
                 true,
                 4,
                 {}},
       InputSpec{"alpha",
                 "Coverage: the image's A, or its one channel (aovs.beauty): where it is 0 "
                 "there is no surface.",
                 true,
                 0,
                 {}},
       InputSpec{"pref",
                 "Rest position X,Y,Z (aovs.pref, for space object): strokes projected on its "
                 "three planes, blended by the surface's facing.",
                 true,
                 3,
                 {}}},
      {OutputSpec{"image",
                  "R,G,B,A: stroke colour where there is ink, paper colour elsewhere, A = 1."}},
      {ParamSpec{
           "space",
           ParamType::choice,
           "screen",
           "screen: strokes fixed to the image; uv: strokes on the surface through the UV AOV; "
           "object: strokes on the surface through the rest position (pref), for meshes "
           "without UVs.",
           0,
           0,
           {"screen", "uv", "object"}},
       ParamSpec{"scale_px",
                 ParamType::number,
                 256.0,
                 "screen: the size in pixels of one TAM tile (its finest level is shown 1:1 at its "
                 "size).",
                 1.0,
                 1e5,
                 {}},
       ParamSpec{"repeat",
                 ParamType::number,
                 8.0,
                 "uv: TAM tiles per UV unit; object: per scene unit.",
                 1e-3,
                 1e5,
                 {}},
       ParamSpec{"rotation_deg",
                 ParamType::number,
                 0.0,
                 "Turns the strokes by this angle.",
                 -360,
                 360,
                 {}},
       ParamSpec{"tone_table",
                 ParamType::choice,
                 "paper",
                 "paper: the paper's Table 1 (monotonic row fixed; 6 tones); measured: breakpoints "
                 "from the TAM's "
                 "measured tones; threshold: Webb's threshold maps, continuous tone.",
                 0,
                 0,
                 {"paper", "measured", "threshold"}},
       ParamSpec{
           "encoding",
           ParamType::choice,
           "srgb",
           "Lightness of the sRGB-encoded light (as the paper's shader saw it) or of linear light.",
           0,
           0,
           {"srgb", "linear"}},
       ParamSpec{"no_uv",
                 ParamType::choice,
                 "screen",
                 "uv: where alpha is 0 (no surface), hatch in screen space or show paper.",
                 0,
                 0,
                 {"screen", "paper"}},
       ParamSpec{"tam",
                 ParamType::object,
                 Json::object(),
                 "The generated TAM's parameters (inkpass tam --help; docs/tam.md); {} is the "
                 "default TAM.",
                 0,
                 0,
                 {}},
       ParamSpec{
           "tam_dir",
           ParamType::string,
           "",
           "A folder written by 'inkpass tam -o DIR' (its tam.json and images) to use instead of "
           "generating from tam; relative to the graph file.",
           0,
           0,
           {}},
       ParamSpec{"stroke_color",
                 ParamType::color,
                 Json::array({0.0, 0.0, 0.0}),
                 "Ink colour, scene-linear. Black by default (docs/look.md).",
                 0.0,
                 1e6,
                 {}},
       ParamSpec{"paper_color",
                 ParamType::color,
                 1.0,
                 "Paper colour, scene-linear (1: no change when multiplied).",
                 0.0,
                 1e6,
                 {}}},
      [](const NodeSetup& setup) {
        std::filesystem::path dir(setup.params.string("tam_dir"));
        if (!dir.empty() && dir.is_relative() && !setup.graph_dir.empty())
          dir = setup.graph_dir / dir;
        return std::make_unique<HatchNode>(
            setup.params, dir.empty() ? std::string() : dir.lexically_normal().string());
      }};
  return spec;
}

}  // namespace inkpass::nodes
#endif
