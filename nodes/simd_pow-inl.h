// x^p on Highway vectors, shared by the node kernels that need a power. PowerOfPositive
// (Grade's gamma): exp(p log x) for x > 0 with Highway's Log and Exp, +inf where that
// overflows float (Highway's Exp is valid only up to 88.7; e^88.72 is float's largest).
// Lanes with x <= 0 give 1: the caller picks what they mean. FastPower (the sRGB curves of
// CelShade and Hatch): 2^(p log2 x) from two short polynomials, for positive normal x.
// Included after hwy/highway.h, once per target (Highway's per-target include guard below).

#if defined(INKPASS_NODES_SIMD_POW_INL_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef INKPASS_NODES_SIMD_POW_INL_H_
#undef INKPASS_NODES_SIMD_POW_INL_H_
#else
#define INKPASS_NODES_SIMD_POW_INL_H_
#endif

#include <hwy/contrib/math/math-inl.h>
#include <hwy/highway.h>

HWY_BEFORE_NAMESPACE();
namespace inkpass::nodes::HWY_NAMESPACE {

template <class D, class V>
HWY_INLINE V PowerOfPositive(D d, V x, V p) {
  namespace hn = hwy::HWY_NAMESPACE;
  const auto safe = hn::IfThenElse(hn::Gt(x, hn::Zero(d)), x, hn::Set(d, 1.0f));
  const auto exponent = hn::Mul(hn::Log(d, safe), p);
  const auto limit = hn::Set(d, 88.72f);
  return hn::IfThenElse(hn::Gt(exponent, limit), hn::Inf(d), hn::Exp(d, hn::Min(exponent, limit)));
}

// log2 x for positive normal x: x = 2^e m with m in [sqrt(1/2), sqrt(2)), log2 m = t Q(t) for
// t = m - 1, Q a Chebyshev fit of degree 8 (mpmath.chebyfit; 5.5e-8 absolute error in float).
// No division, unlike Highway's Log. Zero gives -127; subnormals and negatives give garbage
// the caller must discard.
template <class D, class V>
HWY_INLINE V FastLog2(D d, V x) {
  namespace hn = hwy::HWY_NAMESPACE;
  const hn::RebindToSigned<D> di;
  const auto bits = hn::BitCast(di, x);
  // The exponent of x / sqrt(1/2), floored: 0x3f3504f3 is sqrt(1/2)'s bit pattern.
  const auto e = hn::ShiftRight<23>(hn::Sub(bits, hn::Set(di, 0x3f3504f3)));
  const auto t = hn::Sub(hn::BitCast(d, hn::Sub(bits, hn::ShiftLeft<23>(e))), hn::Set(d, 1.0f));
  // Horner, written out: a loop over the coefficients is not unrolled by GCC 12.
  auto q = hn::MulAdd(hn::Set(d, 0.123109684672f), t, hn::Set(d, -0.205861880513f));
  q = hn::MulAdd(q, t, hn::Set(d, 0.216078225522f));
  q = hn::MulAdd(q, t, hn::Set(d, -0.239169881401f));
  q = hn::MulAdd(q, t, hn::Set(d, 0.287903260925f));
  q = hn::MulAdd(q, t, hn::Set(d, -0.360693268135f));
  q = hn::MulAdd(q, t, hn::Set(d, 0.480910753459f));
  q = hn::MulAdd(q, t, hn::Set(d, -0.72134746825f));
  q = hn::MulAdd(q, t, hn::Set(d, 1.44269500357f));
  return hn::MulAdd(t, q, hn::ConvertTo(d, e));
}

// 2^y: y = k + f with k = round(y), 2^f = P(f) on [-1/2, 1/2], P a Chebyshev fit of degree 6
// (9.5e-8 relative error in float), 2^k put in the exponent. y is clamped to [-126, 128]:
// 2^128 is +inf, below 2^-126 is flushed to 2^-126 times P.
template <class D, class V>
HWY_INLINE V FastExp2(D d, V y) {
  namespace hn = hwy::HWY_NAMESPACE;
  const hn::RebindToSigned<D> di;
  y = hn::Min(hn::Max(y, hn::Set(d, -126.0f)), hn::Set(d, 128.0f));
  const auto k = hn::Round(y);
  const auto f = hn::Sub(y, k);
  auto p = hn::MulAdd(hn::Set(d, 0.000154614446986f), f, hn::Set(d, 0.00134004281776f));
  p = hn::MulAdd(p, f, hn::Set(d, 0.00961805667852f));
  p = hn::MulAdd(p, f, hn::Set(d, 0.0555032722667f));
  p = hn::MulAdd(p, f, hn::Set(d, 0.240226509223f));
  p = hn::MulAdd(p, f, hn::Set(d, 0.693147206703f));
  p = hn::MulAdd(p, f, hn::Set(d, 1.0f));
  const auto scale = hn::ShiftLeft<23>(hn::Add(hn::ConvertTo(di, k), hn::Set(di, 127)));
  return hn::Mul(p, hn::BitCast(d, scale));
}

// x^p for positive normal x, within about 1e-6 relative while |p log2 x| < 30 (the float
// rounding of p log2 x is the rest): what the sRGB curves need on [0.003, 1].
template <class D, class V>
HWY_INLINE V FastPower(D d, V x, float p) {
  namespace hn = hwy::HWY_NAMESPACE;
  return FastExp2(d, hn::Mul(FastLog2(d, x), hn::Set(d, p)));
}

}  // namespace inkpass::nodes::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#endif  // per-target include guard
