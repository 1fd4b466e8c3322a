// SIMD == scalar reference for every row kernel of nodes/kernels.h, on every Highway target
// this build compiled and this CPU runs (design.md, nodes: bit for bit where the operation
// allows, otherwise within a stated ULP tolerance).
//
// Rows come from core Planes (64-byte aligned, padded to 16 floats), so the kernels run on
// whole vectors exactly as the engine calls them; one extra row after each output is a
// guard that must stay untouched (a kernel may write up to the padded width, never past it).

#include <gtest/gtest.h>
#include <hwy/targets.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <iostream>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "core/image.h"
#include "core/simd.h"
#include "nodes/kernels.h"
#include "nodes/node_test_support.h"

namespace inkpass {
namespace {

namespace k = nodes::kernels;
using test::same_bits;
using test::ulp_distance;

constexpr int kWidths[] = {1, 15, 16, 17, 1000};
constexpr float kGuard = 12345.678f;

// Dispatch back to the CPU's best target however the test ends.
struct ResetTargets {
  ~ResetTargets() { hwy::SetSupportedTargetsForTest(0); }
};

// One kernel call on rows of `inputs` (row i = input i), writing `out`.
using RowCall = std::function<void(bool simd, const Plane& inputs, float* out, int width)>;

struct Comparison {
  int64_t max_ulp = 0;  // over every target, width and pixel
  int mismatches = 0;   // pixels not bit-exact
};

// How strict a comparison is on one target.
enum class Rule {
  bits,  // bit for bit
  ulp,   // within `ulp` units in the last place
};

Comparison compare_on_every_target(const char* kernel, int inputs, const RowCall& call, Rule rule,
                                   int64_t ulp = 0, uint32_t seed = 1) {
  ResetTargets reset;
  Comparison result;
  const auto targets = hwy::SupportedAndGeneratedTargets();
  EXPECT_FALSE(targets.empty());
  for (int64_t target : targets) {
    hwy::SetSupportedTargetsForTest(target);
    const char* target_name = hwy::TargetName(target);
    for (int width : kWidths) {
      std::mt19937 rng(seed + uint32_t(width));
      Plane in(width, inputs);
      for (int r = 0; r < inputs; ++r) test::fill_kernel_values(in.row(r), int(in.stride()), rng);
      Plane simd_out(width, 2), reference_out(width, 2);
      std::fill_n(simd_out.row(1), simd_out.stride(), kGuard);
      call(true, in, simd_out.row(0), width);
      call(false, in, reference_out.row(0), width);
      for (int x = 0; x < int(simd_out.stride()); ++x) {
        if (simd_out.at(x, 1) == kGuard) continue;
        ADD_FAILURE() << kernel << " on " << target_name << " wrote past the padded row (width "
                      << width << ")";
        return result;
      }
      for (int x = 0; x < width; ++x) {
        const float s = simd_out.at(x, 0), r = reference_out.at(x, 0);
        if (same_bits(s, r)) continue;
        ++result.mismatches;
        const int64_t d = ulp_distance(s, r);
        result.max_ulp = std::max(result.max_ulp, d);
        bool ok = false;
        if (rule == Rule::ulp) ok = d <= ulp;
        if (ok) continue;
        std::ostringstream inputs_text;
        inputs_text.precision(9);
        for (int i = 0; i < inputs; ++i) inputs_text << (i ? ", " : "") << in.at(x, i);
        ADD_FAILURE() << kernel << " on target " << target_name << ", width " << width << ", x "
                      << x << ": inputs (" << inputs_text.str() << ") SIMD " << s << " reference "
                      << r << " (" << d << " ulp apart)";
        return result;  // one report per kernel is enough
      }
    }
  }
  return result;
}

TEST(KernelSimd, EveryCompiledTargetIsTested) {
  const auto targets = hwy::SupportedAndGeneratedTargets();
  ASSERT_FALSE(targets.empty());
  std::string names;
  for (int64_t t : targets) names += std::string(names.empty() ? "" : " ") + hwy::TargetName(t);
  RecordProperty("targets", names);
  std::cout << "Highway targets compiled and supported here: " << names << "\n";
  // A scalar-only list would make every comparison below trivial.
#if HWY_ARCH_X86
  EXPECT_GE(targets.size(), 2u) << names;
#endif
}

TEST(KernelSimd, MultiplyIsBitExact) {
  compare_on_every_target(
      "multiply", 2,
      [](bool simd, const Plane& in, float* out, int w) {
        (simd ? k::multiply_row_simd : k::multiply_row_reference)(in.row(0), in.row(1), out, w);
      },
      Rule::bits);
}

TEST(KernelSimd, AddIsBitExact) {
  compare_on_every_target(
      "add", 2,
      [](bool simd, const Plane& in, float* out, int w) {
        (simd ? k::add_row_simd : k::add_row_reference)(in.row(0), in.row(1), out, w);
      },
      Rule::bits);
}

// The row calls of the kernels with a multiply feeding an add.
const RowCall kScreen = [](bool simd, const Plane& in, float* out, int w) {
  (simd ? k::screen_row_simd : k::screen_row_reference)(in.row(0), in.row(1), out, w);
};
const RowCall kOver = [](bool simd, const Plane& in, float* out, int w) {
  (simd ? k::over_row_simd : k::over_row_reference)(in.row(0), in.row(1), in.row(2), out, w);
};
constexpr float kMix = 0.3f;
const RowCall kMixMasked = [](bool simd, const Plane& in, float* out, int w) {
  (simd ? k::mix_row_simd : k::mix_row_reference)(in.row(0), in.row(1), in.row(2), kMix, out, w);
};
const RowCall kMixUnmasked = [](bool simd, const Plane& in, float* out, int w) {
  (simd ? k::mix_row_simd : k::mix_row_reference)(in.row(0), in.row(1), nullptr, kMix, out, w);
};
constexpr k::GradeChannel kGradeLinear{1.7f, -0.13f, 1.0f};
const RowCall kGrade1 = [](bool simd, const Plane& in, float* out, int w) {
  (simd ? k::grade_row_simd : k::grade_row_reference)(in.row(0), kGradeLinear, out, w);
};

// What the design asks: bit for bit on every target. GCC would contract a * b + c into one
// FMA on AVX2/AVX3 (rounding once where the references round twice); nodes/ is built with
// -ffp-contract=off so it does not.
TEST(KernelSimd, MulAddKernelsAreBitExactOnEveryTarget) {
  compare_on_every_target("screen", 2, kScreen, Rule::bits);
  compare_on_every_target("over", 3, kOver, Rule::bits);
  compare_on_every_target("mix (mask)", 3, kMixMasked, Rule::bits);
  compare_on_every_target("mix (no mask)", 2, kMixUnmasked, Rule::bits);
  compare_on_every_target("grade (gamma 1)", 1, kGrade1, Rule::bits);
}

// Mix at the ends of its range: mix 0 must give a, on every target.
TEST(KernelSimd, MixZeroGivesA) {
  ResetTargets reset;
  for (int64_t target : hwy::SupportedAndGeneratedTargets()) {
    hwy::SetSupportedTargetsForTest(target);
    std::mt19937 rng(7);
    Plane in(1000, 3), out(1000, 1);
    for (int r = 0; r < 3; ++r) test::fill_kernel_values(in.row(r), int(in.stride()), rng);
    k::mix_row_simd(in.row(0), in.row(1), in.row(2), 0.0f, out.row(0), 1000);
    for (int x = 0; x < 1000; ++x)
      ASSERT_EQ(out.at(x, 0), in.at(x, 0)) << hwy::TargetName(target) << " x " << x;
  }
}

// Grade with gamma != 1 computes v^(1/gamma) as Exp(Log(v) * (1/gamma)) (Highway's
// contrib math, about 1 ulp each) where the reference calls std::pow. An error e in
// ln(out) becomes a relative error e in out, i.e. |ln out| times more ulps, so the
// tolerance grows with |ln out|. Measured (every target here; 900k values from 1e-44 to
// 1e38, inverse gammas 0.01 to 100): at most 1.69 * (1 + |ln out|) ulp (59 ulp for
// 2.7e32^(1/2.2)); for v in (0, 4] and gamma 0.45 to 2.2 at most 14 ulp, 3 ulp for gamma 2.2.
// Tolerance: 2 * (1 + |ln out|) ulp for normal results; results below FLT_MIN (subnormal,
// where Exp is not ulp-accurate) within FLT_MIN; v <= 0 passes through, equal bits.
// Results that overflow float are GradeGammaOverflowGivesInfinity's.
constexpr float kInverseGammas[] = {1 / 2.2f, 2.2f, 0.5f, 1 / 0.45f, 3.0f, 0.1f, 10.0f};

void fill_grade_inputs(Plane& in, std::mt19937& rng) {
  std::uniform_real_distribution<float> exponent(-44.0f, 38.0f);
  std::uniform_real_distribution<float> ordinary(-4.0f, 4.0f);
  std::uniform_int_distribution<int> kind(0, 5);
  for (int x = 0; x < int(in.stride()); ++x) {
    const int k = kind(rng);
    in.at(x, 0) = k == 0   ? ((x & 1) ? -0.0f : 0.0f)
                  : k == 1 ? -std::pow(10.0f, exponent(rng))
                  : k == 2 ? ordinary(rng)
                           : std::pow(10.0f, exponent(rng));
  }
}

TEST(KernelSimd, GradeGammaIsWithinUlpTolerance) {
  ResetTargets reset;
  for (int64_t target : hwy::SupportedAndGeneratedTargets()) {
    hwy::SetSupportedTargetsForTest(target);
    for (float inverse_gamma : kInverseGammas) {
      for (int width : {1, 15, 16, 17, 1000, 4000}) {
        std::mt19937 rng(uint32_t(width) * 31u + uint32_t(inverse_gamma * 1000));
        Plane in(width, 1), simd(width, 1), reference(width, 1);
        fill_grade_inputs(in, rng);
        const k::GradeChannel g{1.0f, 0.0f, inverse_gamma};
        k::grade_row_simd(in.row(0), g, simd.row(0), width);
        k::grade_row_reference(in.row(0), g, reference.row(0), width);
        int positive_checked = 0;
        for (int x = 0; x < width; ++x) {
          const float v = in.at(x, 0), s = simd.at(x, 0), r = reference.at(x, 0);
          auto where = [&] {
            std::ostringstream text;
            text << "target " << hwy::TargetName(target) << ", 1/gamma " << inverse_gamma
                 << ", width " << width << ", x " << x << ", v " << v << ": SIMD " << s
                 << " reference " << r;
            return text.str();
          };
          if (!(v > 0.0f)) {  // v = 1 * in + 0: the input, with -0 turned into +0
            ASSERT_TRUE(same_bits(s, r)) << where();
            ASSERT_EQ(s, v) << where();
            continue;
          }
          if (std::isinf(r)) continue;  // overflow: GradeGammaOverflowGivesInfinity below
          if (r < std::numeric_limits<float>::min()) {
            ASSERT_LE(std::abs(s - r), std::numeric_limits<float>::min()) << where();
            continue;
          }
          const double log_out = std::abs(std::log(double(r)));
          ASSERT_LE(double(ulp_distance(s, r)), 2.0 * (1.0 + log_out)) << where();
          ++positive_checked;
        }
        if (width >= 1000) {
          EXPECT_GT(positive_checked, width / 10);  // the tolerance branch ran
        }
      }
    }
  }
}

// For v in the range images hold, the figure above: at most 16 ulp (14 measured).
TEST(KernelSimd, GradeGammaIsWithin16UlpForDisplayRange) {
  ResetTargets reset;
  for (int64_t target : hwy::SupportedAndGeneratedTargets()) {
    hwy::SetSupportedTargetsForTest(target);
    for (float inverse_gamma : {1 / 2.2f, 2.2f, 0.5f, 2.0f}) {
      std::mt19937 rng(11);
      std::uniform_real_distribution<float> value(1e-3f, 4.0f);
      Plane in(4096, 1), simd(4096, 1), reference(4096, 1);
      for (int x = 0; x < 4096; ++x) in.at(x, 0) = value(rng);
      const k::GradeChannel g{1.0f, 0.0f, inverse_gamma};
      k::grade_row_simd(in.row(0), g, simd.row(0), 4096);
      k::grade_row_reference(in.row(0), g, reference.row(0), 4096);
      for (int x = 0; x < 4096; ++x)
        ASSERT_LE(ulp_distance(simd.at(x, 0), reference.at(x, 0)), 16)
            << hwy::TargetName(target) << ", 1/gamma " << inverse_gamma << ", v " << in.at(x, 0)
            << ": SIMD " << simd.at(x, 0) << " reference " << reference.at(x, 0);
    }
  }
}

// Where v^(1/gamma) overflows float the result is +inf, as the reference's: hn::Exp alone
// is valid only up to an argument of 104 and gave 2.6e-38 for 14.6 at gamma 0.01 (the
// parameter's minimum), so GradeRow sends arguments above 88.72 to inf.
TEST(KernelSimd, GradeGammaOverflowGivesInfinity) {
  ResetTargets reset;
  struct Case {
    float v, gamma;
  };
  const Case cases[] = {
      {14.6361f, 0.01f}, {1.16983e14f, 0.1f}, {6.9049e35f, 1 / 2.2f}, {1.6659e29f, 1 / 3.0f}};
  for (int64_t target : hwy::SupportedAndGeneratedTargets()) {
    hwy::SetSupportedTargetsForTest(target);
    for (const Case& c : cases) {
      Plane in(1, 1), simd(1, 1), reference(1, 1);
      in.at(0, 0) = c.v;
      const k::GradeChannel g{1.0f, 0.0f, 1.0f / c.gamma};
      k::grade_row_simd(in.row(0), g, simd.row(0), 1);
      k::grade_row_reference(in.row(0), g, reference.row(0), 1);
      EXPECT_EQ(reference.at(0, 0), std::numeric_limits<float>::infinity());
      EXPECT_EQ(simd.at(0, 0), std::numeric_limits<float>::infinity())
          << hwy::TargetName(target) << ": " << c.v << "^(1/" << c.gamma << ")";
    }
  }
}

// The SIMD policy (core/simd.h): set_simd_enabled(false) sends nodes to the reference.
// Grade with gamma 2.2 is the witness: its SIMD (Exp/Log) and reference (std::pow) differ in
// the last bits on any target, so the node's output shows which of the two ran.
struct RestoreSimd {
  bool was = simd_enabled();
  ~RestoreSimd() { set_simd_enabled(was); }
};

TEST(KernelSimdPolicy, SetSimdEnabledFalseRoutesANodeToTheReference) {
  RestoreSimd restore;
  constexpr int kWidth = 1000;
  auto node = test::make_node("Grade", {{"lift", 0.0},
                                        {"gain", 1.3},
                                        {"gamma", 2.2},
                                        {"offset", 0.0},
                                        {"channels", "rgb"},
                                        {"unpremultiply", false}});
  test::infer_node(*node, {graph::ImageFormat{kWidth, 1, {"R"}}});
  std::mt19937 rng(5);
  Plane in(kWidth, 1), out(kWidth, 1), simd(kWidth, 1), reference(kWidth, 1);
  test::fill_uniform(in, 0.0f, 4.0f, rng);
  const k::GradeChannel g{1.3f, 0.0f, 1.0f / 2.2f};
  k::grade_row_simd(in.row(0), g, simd.row(0), kWidth);
  k::grade_row_reference(in.row(0), g, reference.row(0), kWidth);
  int differ = 0;
  for (int x = 0; x < kWidth; ++x) differ += !same_bits(simd.at(x, 0), reference.at(x, 0));
  ASSERT_GT(differ, 10) << "SIMD and reference agree: this test could not tell them apart";

  const float* in_row = in.row(0);
  const float* const port[] = {in_row};
  const float* const* ports[] = {port};
  float* outputs[] = {out.row(0)};
  auto run = [&] {
    dynamic_cast<const graph::PixelNode&>(*node).process_row(
        graph::RowArgs{ports, outputs, kWidth, 0});
  };

  set_simd_enabled(true);
  run();
  for (int x = 0; x < kWidth; ++x)
    ASSERT_TRUE(same_bits(out.at(x, 0), simd.at(x, 0))) << "SIMD on, x " << x;
  set_simd_enabled(false);
  EXPECT_FALSE(simd_enabled());
  run();
  for (int x = 0; x < kWidth; ++x)
    ASSERT_TRUE(same_bits(out.at(x, 0), reference.at(x, 0))) << "SIMD off, x " << x;
}

// The merge nodes share BinaryMergeNode: with SIMD off, Screen must give the reference's
// bits even where the FMA-contracted SIMD kernel differs (on AVX2/AVX3; elsewhere both agree).
TEST(KernelSimdPolicy, SetSimdEnabledFalseRoutesAMergeToTheReference) {
  RestoreSimd restore;
  constexpr int kWidth = 1000;
  auto node = test::make_node("Screen", graph::Json::object());
  test::infer_node(*node,
                   {graph::ImageFormat{kWidth, 1, {"R"}}, graph::ImageFormat{kWidth, 1, {"R"}}});
  std::mt19937 rng(6);
  Plane a(kWidth, 1), b(kWidth, 1), out(kWidth, 1), reference(kWidth, 1);
  test::fill_kernel_values(a.row(0), kWidth, rng);
  test::fill_kernel_values(b.row(0), kWidth, rng);
  k::screen_row_reference(a.row(0), b.row(0), reference.row(0), kWidth);
  const float* const a_port[] = {a.row(0)};
  const float* const b_port[] = {b.row(0)};
  const float* const* ports[] = {a_port, b_port};
  float* outputs[] = {out.row(0)};
  set_simd_enabled(false);
  dynamic_cast<const graph::PixelNode&>(*node).process_row(
      graph::RowArgs{ports, outputs, kWidth, 0});
  for (int x = 0; x < kWidth; ++x)
    ASSERT_TRUE(same_bits(out.at(x, 0), reference.at(x, 0))) << "x " << x;
}

}  // namespace
}  // namespace inkpass
