// x^p on Highway vectors, shared by the node kernels that need a power (Grade's gamma,
// CelShade's sRGB curve): exp(p log x) for x > 0, +inf where that overflows float (Highway's
// Exp is valid only up to 88.7; e^88.72 is float's largest). Lanes with x <= 0 give 1: the
// caller picks what they mean. Included after hwy/highway.h, once per target (Highway's
// per-target include guard below).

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

}  // namespace inkpass::nodes::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#endif  // per-target include guard
