// Hatch (method.md §3): ink coverage is monotonic in light over the whole range; constant
// light gives the TAM tone's measured mean; UV-space hatching of a rotated UV AOV rotates
// the strokes; the mip level follows the footprint.

#include <gtest/gtest.h>
#include <hwy/targets.h>

#include <bit>
#include <cmath>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>

#include "core/simd.h"
#include "graph/engine.h"
#include "graph/graph.h"
#include "io/image_io.h"
#include "nodes/all_nodes.h"
#include "nodes/cel_kernels.h"
#include "nodes/hatch_kernels.h"
#include "nodes/node_test_support.h"
#include "support/test_support.h"

namespace inkpass::nodes {
namespace {

// A small TAM keeps the suite fast (also under ASan); the properties do not depend on size.
const char* kSmallTam = R"({"sizes": [16, 32, 64], "candidates": 24})";

std::shared_ptr<const tam::Tam> small_tam() {
  return tam::cached_tam(tam::tam_params_from_json(nlohmann::json::parse(kSmallTam)));
}

// Mean darkness (1 - value) over one tile of the finest level at `lod`.
double mean_ink(const tam::Tam& tam, const kernels::ToneBlend& blend, float lod) {
  const int n = tam.size(tam.levels() - 1);
  double sum = 0;
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x)
      sum += 1.0 - kernels::hatch_value(tam, blend, x + 0.5f, y + 0.5f, lod);
  return sum / double(n * n);
}

TEST(Hatch, PaperTableFixedRowIsMonotonic) {
  // Darker tone indices as light falls, never the other way (the paper's row 0.5364..0.7351
  // blended 1 with 2, which would have lightened the image as light fell).
  float previous_darkness = -1;
  for (int i = 1000; i >= 0; --i) {
    auto b = kernels::paper_tone_blend(float(i) / 1000);
    float darkness = float(b.dark) - b.light_weight * float(b.dark - b.light);
    EXPECT_GE(darkness, previous_darkness - 1e-5f) << "L = " << float(i) / 1000;
    previous_darkness = darkness;
  }
  auto fixed = kernels::paper_tone_blend(0.6f);
  EXPECT_EQ(fixed.dark, 1);
  EXPECT_EQ(fixed.light, 1);
}

TEST(Hatch, InkCoverageIsMonotonicInLight) {
  auto tam = small_tam();
  for (bool paper : {true, false}) {
    for (float lod : {0.0f, 0.5f, 1.0f}) {
      double previous = -1;
      for (int i = 100; i >= 0; --i) {
        float l = float(i) / 100;
        auto blend = paper ? kernels::paper_tone_blend(l)
                           : kernels::measured_tone_blend(kernels::measured_tone_means(*tam), l);
        double ink = mean_ink(*tam, blend, lod);
        EXPECT_GE(ink, previous - 1e-9)
            << (paper ? "paper" : "measured") << " lod " << lod << " L " << l;
        previous = ink;
      }
      EXPECT_LT(
          mean_ink(*tam,
                   paper ? kernels::paper_tone_blend(1)
                         : kernels::measured_tone_blend(kernels::measured_tone_means(*tam), 1),
                   lod),
          1e-9);  // white at full light
    }
  }
}

TEST(Hatch, ConstantLightGivesTheToneMeasuredMean) {
  auto tam = small_tam();
  for (int t = 0; t < tam->tones(); ++t) {
    double average = 0;
    for (double m : tam->measured_tone[size_t(t)]) average += m / double(tam->levels());
    auto blend =
        kernels::measured_tone_blend(kernels::measured_tone_means(*tam), float(1 - average));
    for (int level = 0; level < tam->levels(); ++level) {
      float lod = float(tam->levels() - 1 - level);
      // Bilinear lookups at texel centres of the finest level resample coarser levels, which
      // keeps the mean; the images of a tone differ between levels by their measured tones.
      EXPECT_NEAR(mean_ink(*tam, blend, lod), tam->measured_tone[size_t(t)][size_t(level)], 0.01)
          << "tone " << t << " level " << level;
      // And that is the tone asked for: a blank TAM (every measured tone 0) passed the line
      // above, whose expectation comes from the TAM itself.
      EXPECT_NEAR(mean_ink(*tam, blend, lod), tam->targets[size_t(t)], 0.02)
          << "tone " << t << " level " << level;
    }
  }
}

TEST(Hatch, MipLevelFollowsTheFootprint) {
  EXPECT_FLOAT_EQ(kernels::footprint_lod(1), 0);
  EXPECT_FLOAT_EQ(kernels::footprint_lod(0.25f), 0);  // magnified: the finest level
  EXPECT_FLOAT_EQ(kernels::footprint_lod(3), std::log2(3.0f));
  EXPECT_FLOAT_EQ(kernels::footprint_lod(6) - kernels::footprint_lod(3),
                  1.0f);  // 2x denser: one coarser
  // lod 1 reads the level of half the finest size, and nothing else.
  auto tam = small_tam();
  kernels::ToneBlend tone2{2, 2, 0};
  const int finest = tam->levels() - 1;
  const Plane& half = tam->images[2][size_t(finest - 1)];
  for (int y = 0; y < half.height(); ++y)
    for (int x = 0; x < half.width(); ++x)
      EXPECT_NEAR(kernels::hatch_value(*tam, tone2, 2 * x + 1.0f, 2 * y + 1.0f, 1.0f),
                  half.at(x, y), 1e-6);
}

// Runs a Hatch in UV space over a UV AOV through the engine; returns the R plane.
Plane hatch_over_uv(const Image& uv) {
  test::ScratchDir dir;
  Image aovs(uv.width(), uv.height());
  aovs.add_channel("UV.U") = uv.plane("U");
  aovs.add_channel("UV.V") = uv.plane("V");
  for (const char* c : {"light.R", "light.G", "light.B"}) aovs.add_channel(c).fill(0.35f);
  test::write_float_exr(aovs, dir.file("aovs.exr"));
  std::string text = std::string(R"({"format": "inkpass-graph", "version": 1, "nodes": {
    "r": {"type": "Read", "params": {"path": "aovs.exr"}},
    "h": {"type": "Hatch", "inputs": {"light": "r.light", "uv": "r.uv"},
          "params": {"space": "uv", "repeat": 1, "tone_table": "measured", "tam": )") +
                     kSmallTam + R"(}},
    "out": {"type": "Write", "inputs": {"image": "h"}, "params": {"path": "h.exr", "type": "float"}}}})";
  graph::Cache cache;
  return test::run_graph(text, dir.file("g.jsonc"), "h", cache)->plane("R");
}

// Object space (issue 15): strokes follow the rest position, not the screen. A tilted flat
// object, moved 13 px right between two frames: each pixel of the moved frame equals the pixel
// 13 to its left in the first (the strokes ride along, bit for bit); in screen space they
// stay put. The surface, which has no UVs, is hatched with strokes, not a flat tone.
TEST(Hatch, ObjectSpaceStrokesMoveWithTheObject) {
  constexpr int kW = 96, kH = 64, kShift = 13;
  test::ScratchDir dir;
  auto write_frame = [&](int offset, const std::string& name) {
    Image aovs(kW, kH);
    Plane& x_rest = aovs.add_channel("Pref.X");
    Plane& y_rest = aovs.add_channel("Pref.Y");
    Plane& z_rest = aovs.add_channel("Pref.Z");
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x) {
        x_rest.at(x, y) = float(x - offset) / 40.0f;
        y_rest.at(x, y) = float(y) / 40.0f;
        z_rest.at(x, y) = 0.25f * float(x - offset) / 40.0f;
      }
    for (const char* c : {"light.R", "light.G", "light.B"}) aovs.add_channel(c).fill(0.35f);
    test::write_float_exr(aovs, dir.file(name));
  };
  write_frame(0, "a.exr");
  write_frame(kShift, "b.exr");
  auto hatch = [&](const std::string& file, const std::string& space) {
    const std::string text = R"({"format": "inkpass-graph", "version": 1, "nodes": {
      "r": {"type": "Read", "params": {"path": ")" +
                             file + R"("}},
      "h": {"type": "Hatch", "inputs": {"light": "r.light", "pref": "r.pref"},
            "params": {"space": ")" +
                             space + R"(", "repeat": 2, "scale_px": 48,
                       "tone_table": "measured", "tam": )" +
                             kSmallTam + R"(}},
      "out": {"type": "Write", "inputs": {"image": "h"}, "params": {"path": "h.exr", "type": "float"}}}})";
    graph::Cache cache;
    return test::run_graph(text, dir.file("g.jsonc"), "h", cache)->plane("R");
  };
  auto moved_pixels_differing = [&](const Plane& a, const Plane& b) {
    int differ = 0;
    for (int y = 2; y < kH - 2; ++y)
      for (int x = 2; x < kW - kShift - 2; ++x) differ += a.at(x, y) != b.at(x + kShift, y) ? 1 : 0;
    return differ;
  };
  const Plane object_a = hatch("a.exr", "object"), object_b = hatch("b.exr", "object");
  EXPECT_EQ(moved_pixels_differing(object_a, object_b), 0);
  float darkest = 1, lightest = 0;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      darkest = std::min(darkest, object_a.at(x, y));
      lightest = std::max(lightest, object_a.at(x, y));
    }
  EXPECT_LT(darkest, 0.3f) << "strokes";
  EXPECT_GT(lightest, 0.9f) << "paper between them";
  const Plane screen_a = hatch("a.exr", "screen"), screen_b = hatch("b.exr", "screen");
  EXPECT_GT(moved_pixels_differing(screen_a, screen_b), (kH - 4) * (kW - kShift - 4) / 10);
}

// space object without the pref input is a validation error naming it.
TEST(Hatch, ObjectSpaceNeedsPref) {
  test::ScratchDir dir;
  Image aovs(8, 8);
  for (const char* c : {"light.R", "light.G", "light.B"}) aovs.add_channel(c).fill(0.35f);
  test::write_float_exr(aovs, dir.file("a.exr"));
  const std::string text = R"({"format": "inkpass-graph", "version": 1, "nodes": {
    "r": {"type": "Read", "params": {"path": "a.exr"}},
    "h": {"type": "Hatch", "inputs": {"light": "r.light"}, "params": {"space": "object"}},
    "out": {"type": "Write", "inputs": {"image": "h"}, "params": {"path": "h.exr"}}}})";
  graph::Cache cache;
  try {
    test::run_graph(text, dir.file("g.jsonc"), "h", cache);
    ADD_FAILURE() << "space object without pref ran";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("space 'object' needs the pref input"), std::string::npos)
        << e.what();
  }
}

// A mesh without texture coordinates gives UVs that do not vary (derivatives all 0). A
// UV-space Hatch hatches those covered pixels in screen space, as a screen-space Hatch
// does, and warns once with how many there were; pixels whose UVs vary keep UV space, and
// coverage comes from the beauty's A. Before, they were one flat tone, with no word.
TEST(Hatch, UvSpaceWithoutUvsHatchesInScreenSpaceAndSaysSo) {
  const int w = 64, h = 48, covered_w = 40, uv_rows = 8;
  test::ScratchDir dir;
  Image aovs(w, h);
  for (const char* c : {"R", "G", "B"}) aovs.add_channel(c).fill(0.2f);
  Plane& a = aovs.add_channel("A");
  for (const char* c : {"light.R", "light.G", "light.B"}) aovs.add_channel(c).fill(0.35f);
  Plane &u = aovs.add_channel("UV.U"), &v = aovs.add_channel("UV.V");
  for (const char* c : {"UVd.X", "UVd.Y", "UVd.Z", "UVd.W"}) aovs.add_channel(c);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      a.at(x, y) = x < covered_w ? 1.0f : 0.0f;
      const bool varies = y < uv_rows;
      u.at(x, y) = varies ? (x + 0.5f) / 64 : 0.0f;
      v.at(x, y) = varies ? (y + 0.5f) / 64 : 1.0f;
      aovs.plane("UVd.X").at(x, y) = varies ? 1.0f / 64 : 0.0f;
      aovs.plane("UVd.W").at(x, y) = varies ? 1.0f / 64 : 0.0f;
    }
  test::write_float_exr(aovs, dir.file("aovs.exr"));
  auto graph = [&](const std::string& space) {
    return std::string(R"({"format": "inkpass-graph", "version": 1, "nodes": {
      "r": {"type": "Read", "params": {"path": "aovs.exr"}},
      "h": {"type": "Hatch", "inputs": {"light": "r.light", "uv": "r.uv", "uvd": "r.uvd",
                                          "alpha": "r.beauty"},
            "params": {"space": ")") +
           space + R"(", "scale_px": 32, "repeat": 1, "tone_table": "measured", "tam": )" +
           kSmallTam + R"(}},
      "out": {"type": "Write", "inputs": {"image": "h"}, "params": {"path": "h.exr", "type": "float"}}}})";
  };
  const bool simd_before = simd_enabled();
  for (bool simd : {true, false}) {
    set_simd_enabled(simd);
    graph::Cache cache;
    std::vector<Diagnostic> warnings;
    const auto uv =
        test::run_graph(graph("uv"), dir.file("uv.jsonc"), "h", cache, {}, nullptr, &warnings);
    const auto screen = test::run_graph(graph("screen"), dir.file("screen.jsonc"), "h", cache);
    ASSERT_EQ(warnings.size(), 1u) << "simd " << simd;
    EXPECT_EQ(warnings[0].code, "hatch-no-uv");
    EXPECT_NE(warnings[0].message.find("frame 1: 1600 of 1920 covered pixels (83.3%) have no "
                                       "texture coordinates"),
              std::string::npos)
        << warnings[0].message;
    int uv_differs = 0;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < covered_w; ++x) {
        const float in_uv = uv->plane("R").at(x, y), on_screen = screen->plane("R").at(x, y);
        if (y >= uv_rows)
          ASSERT_EQ(in_uv, on_screen) << "no UVs at " << x << "," << y << " simd " << simd;
        else
          uv_differs += in_uv != on_screen;
      }
    EXPECT_GT(uv_differs, covered_w * uv_rows / 4) << "rows with UVs stay in UV space";
  }
  set_simd_enabled(simd_before);
}

// Hatch's coverage input takes an image's A, or a one-channel mask; anything else is a
// problem validation names.
TEST(Hatch, CoverageIsTheAlphaOfAnImageOrAOneChannelMask) {
  test::ScratchDir dir;
  Image aovs(8, 8);
  for (const char* c : {"light.R", "light.G", "light.B", "albedo.R", "albedo.G", "albedo.B"})
    aovs.add_channel(c).fill(0.5f);
  test::write_float_exr(aovs, dir.file("aovs.exr"));
  const std::string text = R"({"format": "inkpass-graph", "version": 1, "nodes": {
    "r": {"type": "Read", "params": {"path": "aovs.exr"}},
    "h": {"type": "Hatch", "inputs": {"light": "r.light", "alpha": "r.albedo"}},
    "out": {"type": "Write", "inputs": {"image": "h"}, "params": {"path": "h.exr"}}}})";
  graph::Graph g;
  std::vector<Diagnostic> diagnostics;
  ASSERT_TRUE(
      graph::load_graph_text(text, dir.file("g.jsonc"), nodes::registry(), {}, g, diagnostics));
  graph::Plan plan;
  ExitCode code = ExitCode::ok;
  EXPECT_FALSE(graph::compile(g, 1, {}, plan, diagnostics, code));
  ASSERT_FALSE(diagnostics.empty());
  EXPECT_EQ(diagnostics[0].code, "input-channels");
  EXPECT_NE(diagnostics[0].message.find("input 'alpha' has channels R,G,B: it needs an A "
                                        "channel, or one channel"),
            std::string::npos)
      << diagnostics[0].message;
}

TEST(Hatch, RotatedUvRotatesTheStrokes) {
  const int n = 64;  // one TAM tile (finest 64) over 64 px: footprint 1, the finest level
  Image straight(n, n), turned(n, n);
  for (const char* c : {"U", "V"}) {
    straight.add_channel(c);
    turned.add_channel(c);
  }
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      straight.plane("U").at(x, y) = (x + 0.5f) / n;
      straight.plane("V").at(x, y) = (y + 0.5f) / n;
      // The UV field turned by 90 degrees: pixel (x, y) shows what (y, n-1-x) showed.
      turned.plane("U").at(x, y) = (y + 0.5f) / n;
      turned.plane("V").at(x, y) = (n - 1 - x + 0.5f) / n;
    }
  Plane a = hatch_over_uv(straight), b = hatch_over_uv(turned);
  double differences = 0, rotated_differences = 0;
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      differences += std::fabs(b.at(x, y) - a.at(x, y));
      rotated_differences += std::fabs(b.at(x, y) - a.at(y, n - 1 - x));
    }
  EXPECT_LT(rotated_differences / (n * n), 1e-4);  // the same strokes, turned
  EXPECT_GT(differences / (n * n), 0.05);          // and not merely the same image
}

}  // namespace
}  // namespace inkpass::nodes

namespace inkpass::nodes {
namespace {

TEST(Hatch, ReadsATamFolderWrittenByInkpassTam) {
  test::ScratchDir dir;
  auto written = test::run_inkpass(
      {"tam", "-o", dir.file("tam"), "--sizes", "16", "32", "64", "--candidates", "24"});
  ASSERT_EQ(written.exit_code, 0) << written.err;
  Image aovs(48, 40);
  for (const char* c : {"light.R", "light.G", "light.B"}) aovs.add_channel(c);
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 48; ++x)
      for (auto& c : aovs.channels()) c.plane.at(x, y) = float(x) / 48;  // a ramp of light
  test::write_float_exr(aovs, dir.file("aovs.exr"));
  auto graph = [&](const std::string& tam_source, const std::string& out) {
    return R"({"format": "inkpass-graph", "version": 1, "nodes": {
      "r": {"type": "Read", "params": {"path": "aovs.exr"}},
      "h": {"type": "Hatch", "inputs": {"light": "r.light"}, "params": {"scale_px": 64, "tone_table": "measured", )" +
           tam_source + R"(}},
      "out": {"type": "Write", "inputs": {"image": "h"}, "params": {"path": ")" +
           out + R"(", "type": "float"}}}})";
  };
  graph::Cache cache;
  const auto from_files =
      test::run_graph(graph(R"("tam_dir": "tam")", "x.exr"), dir.file("g.jsonc"), "h", cache);
  const auto from_params = test::run_graph(graph(std::string(R"("tam": )") + kSmallTam, "x.exr"),
                                           dir.file("g.jsonc"), "h", cache);
  const Plane& files = from_files->plane("R");
  const Plane& generated = from_params->plane("R");
  double difference = 0;
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 48; ++x) difference += std::fabs(files.at(x, y) - generated.at(x, y));
  // The same TAM, once through 8-bit PNGs: only their rounding differs.
  EXPECT_LT(difference / (48 * 40), 0.005);

  std::ofstream(dir.file("missing.jsonc")) << graph(R"("tam_dir": "nowhere")", "x.exr");
  auto missing = test::run_inkpass({"validate", dir.file("missing.jsonc")});
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.err.find("error[tam-dir]: node 'h' (Hatch): tam_dir: cannot open " +
                             dir.file("nowhere/tam.json")),
            std::string::npos)
      << missing.err;
}

}  // namespace
}  // namespace inkpass::nodes

namespace inkpass::nodes {
namespace {

TEST(Hatch, SimdLookupsEqualTheReferenceOnEveryTarget) {
  auto tam = small_tam();
  const kernels::PackedTam packed = kernels::pack_tam(*tam);
  const int width = 203;
  Plane rows(width, 6);
  std::vector<int32_t> dark(256), light(256);
  unsigned seed = 3;
  auto random = [&] {
    seed = seed * 1664525u + 1013904223u;
    return float(seed >> 8) / float(1 << 24);
  };
  for (int x = 0; x < width; ++x) {
    float l = random();
    auto blend = x % 3 ? kernels::paper_tone_blend(l)
                       : kernels::measured_tone_blend(kernels::measured_tone_means(*tam), l);
    dark[size_t(x)] = blend.dark;
    light[size_t(x)] = blend.light;
    rows.at(x, 3) = blend.light_weight;
    rows.at(x, 4) = random();                 // darkness, threshold mode
    rows.at(x, 0) = (random() - 0.3f) * 500;  // u, v: negative and many tiles away
    rows.at(x, 1) = (random() - 0.3f) * 500;
    rows.at(x, 2) = random() * 4 - 0.5f;  // lod below 0 and beyond the coarsest level
  }
  int compared = 0;
  for (bool threshold : {false, true}) {
    kernels::LookupRow row{
        dark.data(), light.data(), rows.row(3), threshold ? rows.row(4) : nullptr,
        rows.row(0), rows.row(1),  rows.row(2), 0.04f};
    Plane reference(width, 1);
    kernels::hatch_lookup_row_reference(*tam, row, width, reference.row(0));
    for (int64_t target : hwy::SupportedAndGeneratedTargets()) {
      hwy::SetSupportedTargetsForTest(target);
      Plane simd(width, 1);
      kernels::hatch_lookup_row_simd(packed, row, width, simd.row(0));
      for (int x = 0; x < width; ++x, ++compared)
        ASSERT_EQ(simd.at(x, 0), reference.at(x, 0))
            << "x " << x << (threshold ? " threshold" : " blend") << " on "
            << hwy::TargetName(target);
    }
    hwy::SetSupportedTargetsForTest(0);
  }
  EXPECT_GT(compared, 2 * width);
}

}  // namespace
}  // namespace inkpass::nodes

namespace inkpass::nodes {
namespace {

// The per-pixel setup of the lookups (texel position, mip level, tone blend) and the final
// colour, SIMD against the references, for every tone table, screen and UV space (with the
// renderer's derivatives or a footprint row), with and without coverage: bit for bit, but
// the mip level, which FastLog2 (simd_pow-inl.h) gives within a few ulps of log2f. Lightness holds
// the tables' breakpoints exactly, values outside [0, 1] and a NaN.
TEST(Hatch, SimdSetupAndShadeEqualTheReferenceOnEveryTarget) {
  // Measured means in binary fractions, so that darkness 1 - L is exactly one of them.
  const std::vector<float> means = {0.0625f, 0.25f, 0.375f, 0.5f, 0.625f, 0.875f};
  const int width = 203;
  Plane in(width, 9);  // u, v, dudx, dudy, dvdx, dvdy, footprint, alpha, lightness
  unsigned seed = 11;
  auto random = [&] {
    seed = seed * 1664525u + 1013904223u;
    return float(seed >> 8) / float(1 << 24);
  };
  // Lightness exactly at a paper-table row's end, and where darkness 1 - L is exactly a
  // measured tone's mean.
  std::vector<float> breakpoints;
  for (const auto& row : kernels::kPaperTable) breakpoints.push_back(row.to);
  for (float m : means) breakpoints.push_back(1.0f - m);
  for (int x = 0; x < width; ++x) {
    in.at(x, 0) = random() * 3 - 1;
    in.at(x, 1) = random() * 3 - 1;
    for (int k = 2; k < 6; ++k) in.at(x, k) = x % 17 == 0 ? 0.0f : (random() - 0.5f) * 0.02f;
    in.at(x, 6) = x % 13 == 0 ? 0.0f : random() * 0.05f;
    in.at(x, 7) = x % 5 == 0 ? 0.0f : random();
    in.at(x, 8) =
        x % 7 == 0 ? breakpoints[size_t(x / 7) % breakpoints.size()] : random() * 1.4f - 0.2f;
  }
  in.at(100, 8) = std::numeric_limits<float>::quiet_NaN();
  int compared = 0;
  for (auto table :
       {kernels::ToneTable::paper, kernels::ToneTable::measured, kernels::ToneTable::threshold})
    for (int space = 0; space < 3; ++space)  // screen, UV with derivatives, UV with footprints
      for (bool coverage : {false, true}) {
        kernels::SetupRow row;
        if (space > 0) row.u = in.row(0), row.v = in.row(1);
        if (space == 1)
          row.dudx = in.row(2), row.dudy = in.row(3), row.dvdx = in.row(4), row.dvdy = in.row(5);
        row.footprint = in.row(6);
        row.alpha = coverage ? in.row(7) : nullptr;
        row.lightness = in.row(8);
        row.x0 = 48;
        row.y = 37;
        row.repeat = 3;
        row.finest = 64;
        row.scale_px = 7;
        row.cos_r = std::cos(0.5f);
        row.sin_r = std::sin(0.5f);
        row.no_uv_paper = coverage;
        row.table = table;
        row.tone_means = &means;
        kernels::SetupCounts counts[2];
        auto run = [&](bool simd, Plane& f, std::vector<int32_t>& dark,
                       std::vector<int32_t>& light) {
          const kernels::SetupOut out{dark.data(), light.data(), f.row(0), f.row(1),
                                      f.row(2),    f.row(3),     f.row(4), f.row(5)};
          counts[simd] = (simd ? kernels::hatch_setup_row_simd
                               : kernels::hatch_setup_row_reference)(row, width, out);
          float* rgba[4] = {f.row(6), f.row(7), f.row(8), f.row(9)};
          (simd ? kernels::hatch_shade_row_simd : kernels::hatch_shade_row_reference)(
              f.row(0), f.row(5), width, {0.1f, 0.2f, 0.3f, 1}, {0.9f, 0.8f, 0.7f, 1}, rgba);
        };
        Plane ref(width, 10);
        std::vector<int32_t> ref_dark(256), ref_light(256);
        run(false, ref, ref_dark, ref_light);
        for (int64_t target : hwy::SupportedAndGeneratedTargets()) {
          hwy::SetSupportedTargetsForTest(target);
          Plane simd(width, 10);
          std::vector<int32_t> dark(256), light(256);
          run(true, simd, dark, light);
          EXPECT_EQ(counts[1].covered, counts[0].covered) << hwy::TargetName(target);
          EXPECT_EQ(counts[1].without_uv, counts[0].without_uv) << hwy::TargetName(target);
          if (space > 0) {
            EXPECT_GT(counts[0].without_uv, 0) << "pixels whose UVs do not vary";
          }
          for (int x = 0; x < width; ++x, ++compared) {
            const std::string where = "x " + std::to_string(x) + " table " +
                                      std::to_string(int(table)) + " space " +
                                      std::to_string(space) + " coverage " +
                                      std::to_string(coverage) + " on " + hwy::TargetName(target);
            for (int k : {2, 3, 5, 6, 7, 8, 9})  // u, v, paper, RGBA; lod below
              ASSERT_EQ(std::bit_cast<uint32_t>(simd.at(x, k)),
                        std::bit_cast<uint32_t>(ref.at(x, k)))
                  << "output row " << k << " at " << where;
            const float lod = ref.at(x, 4);
            ASSERT_NEAR(simd.at(x, 4), lod, 4e-7f * std::max(1.0f, std::abs(lod))) << where;
            if (table == kernels::ToneTable::threshold) {
              ASSERT_EQ(std::bit_cast<uint32_t>(simd.at(x, 1)),
                        std::bit_cast<uint32_t>(ref.at(x, 1)))
                  << "darkness at " << where;
            } else {
              ASSERT_EQ(dark[size_t(x)], ref_dark[size_t(x)]) << "dark tone at " << where;
              ASSERT_EQ(light[size_t(x)], ref_light[size_t(x)]) << "light tone at " << where;
              ASSERT_EQ(std::bit_cast<uint32_t>(simd.at(x, 0)),
                        std::bit_cast<uint32_t>(ref.at(x, 0)))
                  << "light weight at " << where;
            }
          }
        }
        hwy::SetSupportedTargetsForTest(0);
      }
  EXPECT_GT(compared, 18 * width);
}

TEST(Hatch, SimdLightnessIsWithinTwoUlpsOfTheReferenceOnEveryTarget) {
  const int width = 1000;
  Plane r(width, 1), g(width, 1), b(width, 1);
  unsigned seed = 5;
  auto random = [&] {
    seed = seed * 1664525u + 1013904223u;
    return float(seed >> 8) / float(1 << 24) * 1.4f - 0.2f;  // some outside [0, 1]
  };
  for (int x = 0; x < width; ++x)
    r.at(x, 0) = random(), g.at(x, 0) = random(), b.at(x, 0) = random();
  for (bool srgb : {true, false}) {
    Plane reference(width, 1);
    kernels::lightness_row_reference(r.row(0), g.row(0), b.row(0), width, srgb, reference.row(0));
    for (int64_t target : hwy::SupportedAndGeneratedTargets()) {
      hwy::SetSupportedTargetsForTest(target);
      Plane simd(width, 1);
      kernels::lightness_row_simd(r.row(0), g.row(0), b.row(0), width, srgb, simd.row(0));
      for (int x = 0; x < width; ++x) {
        // Linear: the same operations, bit for bit. sRGB: Highway's exp/log against powf.
        const float tolerance = srgb ? 2 * std::numeric_limits<float>::epsilon() : 0.0f;
        ASSERT_NEAR(simd.at(x, 0), reference.at(x, 0), tolerance)
            << "x " << x << " srgb " << srgb << " on " << hwy::TargetName(target);
      }
    }
    hwy::SetSupportedTargetsForTest(0);
  }
}

}  // namespace
}  // namespace inkpass::nodes
