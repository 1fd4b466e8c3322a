// Praun's TAM properties (Praun et al. 2001 §4, method.md §3) on generated TAMs: nesting pixel
// for pixel, constant stroke width across levels, toroidal tiling, tone targets, Webb 2002
// threshold maps, determinism across thread counts, and uniformity with the pyramid fitness.
// Small TAMs (3-4 tones, 32..128 px) keep the suite fast, also under ASan.

#include "tam/tam.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <numbers>

#include "core/parallel.h"
#include "tam/metrics.h"
#include "tam/raster.h"

namespace inkpass::tam {
namespace {

TamParams small_params() {
  TamParams p;
  p.tones = 4;
  p.sizes = {32, 64, 128};
  p.candidates = 40;
  return p;
}

// One generated TAM per parameter set, shared by the tests of this file.
const Tam& tam_for(const TamParams& params) {
  static std::map<std::uint64_t, Tam> tams;
  const auto hash = tam_params_hash(params);
  auto it = tams.find(hash);
  if (it == tams.end()) it = tams.emplace(hash, generate_tam(params)).first;
  return it->second;
}

const Tam& coarse_first() {
  return tam_for(small_params());
}
const Tam& fine_first() {
  TamParams p = small_params();
  p.order = GenerationOrder::fine_first;
  return tam_for(p);
}
const Tam& stipple() {
  TamParams p = small_params();
  p.style = StrokeStyle::stipple;
  return tam_for(p);
}

class TamProperties : public ::testing::TestWithParam<const char*> {
 protected:
  const Tam& tam() const {
    const std::string which = GetParam();
    if (which == "fine_first") return fine_first();
    if (which == "stipple") return stipple();
    return coarse_first();
  }
};

INSTANTIATE_TEST_SUITE_P(Tam, TamProperties,
                         ::testing::Values("coarse_first", "fine_first", "stipple"),
                         [](const auto& param_info) { return std::string(param_info.param); });

// Every stroke of (t, l) is present at the same place in every (t' >= t, l' >= l): the image
// there is at least as dark as the stroke alone makes paper, texel for texel.
TEST_P(TamProperties, NestingPixelForPixel) {
  const Tam& t = tam();
  ASSERT_FALSE(t.strokes.empty());
  for (const Stroke& s : t.strokes) {
    for (int l = 0; l + 1 < t.levels(); ++l)
      ASSERT_GE(s.first_tone[size_t(l)], s.first_tone[size_t(l + 1)]) << "finer levels hold it";
    for (int l = 0; l < t.levels(); ++l) {
      const int n = t.size(l);
      Footprint fp;
      rasterize(s.shape, n, t.images[0][size_t(l)].stride(), fp);
      ASSERT_GT(fp.size(), 0u);
      for (int tone = s.first_tone[size_t(l)]; tone < t.tones(); ++tone) {
        const float* image = t.images[size_t(tone)][size_t(l)].data();
        for (size_t k = 0; k < fp.size(); ++k)
          ASSERT_LE(image[fp.offset[k]], 1.0f - fp.coverage[k] + 1e-6f)
              << "tone " << tone << " level " << l << " texel offset " << fp.offset[k];
      }
    }
  }
  // Darker tones only add ink.
  for (int tone = 1; tone < t.tones(); ++tone)
    for (int l = 0; l < t.levels(); ++l) {
      const Plane& lighter = t.images[size_t(tone - 1)][size_t(l)];
      const Plane& darker = t.images[size_t(tone)][size_t(l)];
      for (int y = 0; y < darker.height(); ++y)
        for (int x = 0; x < darker.width(); ++x) ASSERT_LE(darker.at(x, y), lighter.at(x, y));
    }
}

// Each image is exactly its strokes composited over paper: nothing else is drawn, and no
// texel a stroke reaches is missed. The expectation is independent of the rasteriser's
// scan (its per-column ranges along the major axis, its wrap and merge of self-overlap):
// every texel of each copy's bounding box, the distance to the segment in plain x, y, the
// nearest of the nine toroidal copies, and raster.h's coverage formula
// c = clamp(min(d + 1/2, w/2) - max(d - 1/2, -w/2), 0, 1).
double segment_distance(double px, double py, double ax, double ay, double bx, double by) {
  const double ex = bx - ax, ey = by - ay, e2 = ex * ex + ey * ey;
  const double t = e2 > 0 ? std::clamp(((px - ax) * ex + (py - ay) * ey) / e2, 0.0, 1.0) : 0.0;
  return std::hypot(ax + t * ex - px, ay + t * ey - py);
}

TEST_P(TamProperties, ImagesAreTheirStrokes) {
  const Tam& t = tam();
  for (int l = 0; l < t.levels(); ++l) {
    const int n = t.size(l);
    // Per stroke, its coverage of each texel it reaches at this level.
    std::vector<std::vector<std::pair<int, double>>> cover(t.strokes.size());
    for (size_t k = 0; k < t.strokes.size(); ++k) {
      const StrokeShape& s = t.strokes[k].shape;
      ASSERT_LE(s.length, 1.0);  // nine copies hold the nearest one
      const double hw = s.half_width_px, half = 0.5 * s.length * n;
      const double cx = s.x * n, cy = s.y * n;
      std::vector<double> best(size_t(n) * size_t(n), 0.0);
      for (int ky = -1; ky <= 1; ++ky)
        for (int kx = -1; kx <= 1; ++kx) {
          const double ax = cx - half * s.dir_x + kx * n, ay = cy - half * s.dir_y + ky * n;
          const double bx = cx + half * s.dir_x + kx * n, by = cy + half * s.dir_y + ky * n;
          const int x0 = std::max(0, int(std::floor(std::min(ax, bx) - hw - 1)));
          const int x1 = std::min(n - 1, int(std::ceil(std::max(ax, bx) + hw + 1)));
          const int y0 = std::max(0, int(std::floor(std::min(ay, by) - hw - 1)));
          const int y1 = std::min(n - 1, int(std::ceil(std::max(ay, by) + hw + 1)));
          for (int y = y0; y <= y1; ++y)
            for (int x = x0; x <= x1; ++x) {
              const double d = segment_distance(x + 0.5, y + 0.5, ax, ay, bx, by);
              const double c = std::clamp(std::min(d + 0.5, hw) - std::max(d - 0.5, -hw), 0.0, 1.0);
              double& b = best[size_t(y) * size_t(n) + size_t(x)];
              b = std::max(b, c);
            }
        }
      for (int i = 0; i < n * n; ++i)
        if (best[size_t(i)] > 0) cover[k].emplace_back(i, best[size_t(i)]);
    }
    for (int tone = 0; tone < t.tones(); ++tone) {
      std::vector<double> expected(size_t(n) * size_t(n), 1.0);
      for (size_t k = 0; k < t.strokes.size(); ++k)
        if (t.strokes[k].in_image(tone, l))
          for (const auto& [i, c] : cover[k]) expected[size_t(i)] *= 1.0 - c;
      const Plane& image = t.images[size_t(tone)][size_t(l)];
      double worst = 0;
      for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x)
          worst = std::max(worst, std::abs(double(image.at(x, y)) -
                                           expected[size_t(y) * size_t(n) + size_t(x)]));
      EXPECT_LT(worst, 1e-4) << "tone " << tone << " level " << l;  // float products
    }
  }
}

TEST_P(TamProperties, MeanToneWithinOneHundredthOfTarget) {
  const Tam& t = tam();
  for (int tone = 0; tone < t.tones(); ++tone)
    for (int l = 0; l < t.levels(); ++l) {
      // The mean ink, summed here rather than by mean_darkness (which made measured_tone).
      const Plane& image = t.images[size_t(tone)][size_t(l)];
      double ink = 0;
      for (int y = 0; y < image.height(); ++y)
        for (int x = 0; x < image.width(); ++x) ink += 1.0 - double(image.at(x, y));
      const double measured = ink / (double(image.width()) * image.height());
      EXPECT_NEAR(measured, t.measured_tone[size_t(tone)][size_t(l)], 1e-9);
      EXPECT_NEAR(measured, t.targets[size_t(tone)], 0.01) << "tone " << tone << " level " << l;
    }
}

// Webb 2002: thresholding the level's map at an image's measured tone gives that image,
// black and white at 0.5, exactly.
TEST_P(TamProperties, ThresholdMapReproducesEveryTone) {
  const Tam& t = tam();
  for (int l = 0; l < t.levels(); ++l) {
    const Plane& thr = t.threshold[size_t(l)];
    for (int tone = 0; tone < t.tones(); ++tone) {
      const float at = float(t.measured_tone[size_t(tone)][size_t(l)]);
      const Plane& image = t.images[size_t(tone)][size_t(l)];
      int mismatches = 0, ink = 0;
      for (int y = 0; y < image.height(); ++y)
        for (int x = 0; x < image.width(); ++x) {
          const bool dark = image.at(x, y) < 0.5f;
          ink += dark ? 1 : 0;
          mismatches += dark != (thr.at(x, y) <= at) ? 1 : 0;
        }
      EXPECT_EQ(mismatches, 0) << "tone " << tone << " level " << l;
      EXPECT_GT(ink, 0);
    }
  }
}

// A stroke crossing an edge continues on the other side; differences across the wrap
// seam look like those between any two neighbouring interior columns (rows).
TEST_P(TamProperties, TilesWithoutSeams) {
  const Tam& t = tam();
  for (int l = 0; l < t.levels(); ++l)
    for (int tone = 0; tone < t.tones(); ++tone) {
      const Plane& image = t.images[size_t(tone)][size_t(l)];
      const int n = image.width();
      for (const bool across_x : {true, false}) {
        std::vector<double> steps;  // mean |difference| between line k and line k+1 (mod n)
        for (int k = 0; k < n; ++k) {
          double sum = 0;
          for (int j = 0; j < n; ++j)
            sum += across_x ? std::abs(image.at((k + 1) % n, j) - image.at(k, j))
                            : std::abs(image.at(j, (k + 1) % n) - image.at(j, k));
          steps.push_back(sum / n);
        }
        const double seam = steps.back();  // line n-1 against line 0
        steps.pop_back();
        double mean = 0, sq = 0;
        for (double s : steps) mean += s;
        mean /= double(steps.size());
        for (double s : steps) sq += (s - mean) * (s - mean);
        const double sd = std::sqrt(sq / double(steps.size()));
        EXPECT_LE(std::abs(seam - mean), 4 * sd + 1e-9)
            << "tone " << tone << " level " << l << (across_x ? " x" : " y");
      }
    }
  // Some stroke crosses an edge, and its ink is on both sides of it.
  const int finest = t.levels() - 1, n = t.size(finest);
  bool crossing_found = false;
  for (const Stroke& s : t.strokes) {
    if (!s.in_image(t.tones() - 1, finest)) continue;
    const Plane alone = render_stroke(s.shape, n);
    for (int j = 0; j < n && !crossing_found; ++j) {
      if (alone.at(0, j) < 0.5f && alone.at(n - 1, j) < 0.5f) {
        crossing_found = true;
        const Plane& image = t.images[size_t(t.tones() - 1)][size_t(finest)];
        EXPECT_LT(image.at(0, j), 0.5f);
        EXPECT_LT(image.at(n - 1, j), 0.5f);
      }
    }
    if (crossing_found) break;
  }
  EXPECT_TRUE(crossing_found);
}

// Strokes keep their pixel width at every level: the ink across a stroke, summed along a
// line of texels perpendicular to its major axis, is width_px / cos(angle) at every level.
TEST(TamWidth, ConstantAcrossLevels) {
  const Tam& t = coarse_first();
  const double w = t.params.width_px;
  int measured_strokes = 0;
  for (const Stroke& s : t.strokes) {
    if (s.first_tone[0] != 0 || std::abs(s.shape.dir_x) < 0.99) continue;  // light, horizontal
    std::vector<double> widths;
    for (int l = 0; l < t.levels(); ++l) {
      const int n = t.size(l);
      const Plane& image = t.images[0][size_t(l)];
      std::vector<Plane> others;
      for (const Stroke& other : t.strokes)
        if (&other != &s && other.in_image(0, l)) others.push_back(render_stroke(other.shape, n));
      const int reach = int(std::ceil(w)) + 2;
      // Cross-sections at several places along the stroke; the first that no other stroke
      // comes near is measured.
      for (double f = -0.4; f <= 0.41; f += 0.1) {
        const double cx = s.shape.x * n + f * s.shape.length * n * s.shape.dir_x;
        const int x = (int(std::floor(cx)) % n + n) % n;
        const double yc =
            s.shape.y * n + (std::floor(cx) + 0.5 - s.shape.x * n) * s.shape.dir_y / s.shape.dir_x;
        auto row = [&](int dy) { return ((int(std::floor(yc)) + dy) % n + n) % n; };
        bool alone = true;
        for (const Plane& o : others)
          for (int dy = -reach - 1; dy <= reach + 1 && alone; ++dy)
            alone = o.at(x, row(dy)) == 1.0f;
        if (!alone) continue;
        double ink = 0;
        for (int dy = -reach; dy <= reach; ++dy) ink += 1.0 - image.at(x, row(dy));
        widths.push_back(ink * std::abs(s.shape.dir_x));
        break;
      }
      if (int(widths.size()) != l + 1) break;
    }
    if (int(widths.size()) != t.levels()) continue;
    ++measured_strokes;
    for (size_t l = 0; l < widths.size(); ++l) EXPECT_NEAR(widths[l], w, 0.03) << "level " << l;
  }
  EXPECT_GE(measured_strokes, 1);
}

TEST(TamDeterminism, SameForOneAndTwoThreads) {
  TamParams p = small_params();
  p.seed = 7;
  set_thread_count(1);
  const Tam one = generate_tam(p);
  set_thread_count(2);
  const Tam two = generate_tam(p);
  set_thread_count(0);
  ASSERT_EQ(one.strokes.size(), two.strokes.size());
  for (int tone = 0; tone < one.tones(); ++tone)
    for (int l = 0; l < one.levels(); ++l) {
      const Plane& a = one.images[size_t(tone)][size_t(l)];
      const Plane& b = two.images[size_t(tone)][size_t(l)];
      for (int y = 0; y < a.height(); ++y)
        ASSERT_EQ(0, std::memcmp(a.row(y), b.row(y), sizeof(float) * size_t(a.width())));
      EXPECT_EQ(one.measured_tone[size_t(tone)][size_t(l)],
                two.measured_tone[size_t(tone)][size_t(l)]);
    }
  for (int l = 0; l < one.levels(); ++l)
    for (int y = 0; y < one.size(l); ++y)
      ASSERT_EQ(0, std::memcmp(one.threshold[size_t(l)].row(y), two.threshold[size_t(l)].row(y),
                               sizeof(float) * size_t(one.size(l))));
  // And another seed gives another TAM.
  p.seed = 8;
  const Tam other = generate_tam(p);
  EXPECT_NE(0, std::memcmp(one.images[0][0].row(0), other.images[0][0].row(0),
                           sizeof(float) * size_t(one.size(0))));
}

double mean_uniformity(TamParams p) {
  double sum = 0;
  int count = 0;
  for (std::uint64_t seed : {1, 2}) {
    p.seed = seed;
    const Tam t = generate_tam(p);
    for (int tone = 0; tone < t.tones(); ++tone)
      for (int l = 0; l < t.levels(); ++l, ++count) sum += uniformity(t, tone, l);
  }
  return sum / count;
}

// Praun's pyramid fitness spreads strokes more evenly than the paper's fitness without it
// (docs/tam.md has the full figures), with either candidate pool.
TEST(TamUniformity, PyramidFitnessIsMoreUniform) {
  TamParams p;
  p.tones = 3;
  p.sizes = {32, 64, 128};
  p.candidates = 40;
  p.cross_from_tone = 1;
  for (const CandidatePool pool : {CandidatePool::random, CandidatePool::stratified}) {
    p.pool = pool;
    p.pyramid = false;
    const double without = mean_uniformity(p);
    p.pyramid = true;
    const double with = mean_uniformity(p);
    EXPECT_LT(with, 0.95 * without) << to_string(pool) << ": " << with << " vs " << without;
  }
}

// family_fitness: the cross strokes of the darkest image, drawn alone, are more even than
// with Praun's sum only (which gathers them where the first layer is light).
TEST(TamUniformity, FamilyFitnessSpreadsCrossStrokes) {
  TamParams p;
  p.tones = 4;
  p.sizes = {32, 64, 128};
  p.candidates = 40;
  p.cross_from_tone = 0.3;
  auto cross_layer_std = [&](bool family_fitness) {
    p.family_fitness = family_fitness;
    double sum = 0;
    for (std::uint64_t seed : {1, 2, 3}) {
      p.seed = seed;
      const Tam t = generate_tam(p);
      const int finest = t.levels() - 1, n = t.size(finest);
      Plane cross(n, n);
      cross.fill(1.0f);
      Footprint fp;
      for (const Stroke& s : t.strokes) {
        if (!s.in_image(t.tones() - 1, finest) || std::abs(s.shape.dir_y) < 0.7) continue;
        rasterize(s.shape, n, cross.stride(), fp);
        composite(fp, cross);
      }
      const double tone = mean_darkness(cross);
      sum += local_tone_std(cross, std::max(3, int(std::lround(2 * p.width_px / tone)) | 1)) / tone;
    }
    return sum / 3;
  };
  const double with = cross_layer_std(true), without = cross_layer_std(false);
  EXPECT_LT(with, 0.9 * without) << with << " vs " << without;
}

TEST(TamUniformity, LocalToneStdOfEvenAndUnevenImages) {
  Plane flat(32, 32);
  flat.fill(0.5f);
  EXPECT_NEAR(local_tone_std(flat, 5), 0.0, 1e-12);
  Plane halves(32, 32);
  halves.fill(1.0f);
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x < 16; ++x) halves.at(x, y) = 0.0f;
  // Windows of 1 px see 0 or 1: std 0.5. Wider windows blur the two edges (on the torus).
  EXPECT_NEAR(local_tone_std(halves, 1), 0.5, 1e-12);
  EXPECT_LT(local_tone_std(halves, 9), 0.5);
  EXPECT_GT(local_tone_std(halves, 9), 0.3);
}

TEST(TamContactSheet, TonesAcrossLevelsDown) {
  const Tam& t = coarse_first();
  const Plane sheet = contact_sheet(t, 1, 4);
  const int cell = t.size(t.levels() - 1);
  EXPECT_EQ(sheet.width(), 4 + t.tones() * (cell + 4));
  // Top-left texel of tone 2, level 1 is that image's texel (0, 0).
  const int y0 = 4 + t.size(0) + 4;
  const int x0 = 4 + 2 * (cell + 4);
  EXPECT_EQ(sheet.at(x0 + 5, y0 + 7), t.images[2][1].at(5, 7));
}

}  // namespace
}  // namespace inkpass::tam
