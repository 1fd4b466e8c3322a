// TAM generation: Praun, Hoppe, Webb & Finkelstein 2001, "Real-Time Hatching" §4, as
// method.md §3 specifies it.
//
// Columns are filled from light to dark; each starts as a copy of the one to its left, which
// gives tone nesting. Within a column a level is filled by repeated steps until its mean
// darkness reaches the tone's target: draw `candidates` strokes, score each by Praun's fitness
//
//     fitness(s) = sum over images i of the column that s is drawn into,
//                  sum over pyramid levels p of image i:  (T_ip with s) - T_ip,
//                  divided by the length of s (by its area, for dots),
//
// and keep the best (ties: the lowest candidate index). A pyramid level p of an image is the
// same strokes drawn at 1/2^p of its size with the same pixel width, so strokes that are near
// each other at the finer level overlap there and add less darkness: fitness prefers gaps.
// With `pyramid = false` only p = 0 counts (the paper's method, its Figure 4). Darkness added
// is summed over the candidate's footprint only (raster.h), never over whole images.
// family_fitness (our addition, docs/tam.md): with cross-hatching, the sum also runs over
// the pyramids of an image holding only the candidate's own family (hatch or cross strokes),
// so each layer of hatching is even by itself; Praun's sum alone lets the cross strokes
// gather wherever the first layer happens to be light.
//
// coarse_first (Praun): levels from coarse to fine; a stroke placed at level l is drawn into
// every level l' >= l, so finer levels nest the coarser ones. fine_first (the paper's
// proposal): the finest level is filled with new strokes, then each coarser level picks its
// strokes from those of the next finer level that it lacks (with new strokes, drawn into all
// finer levels too, only if that pool cannot reach the target).
//
// Tone accuracy: a new stroke's length (dot radius) is drawn at most as long as the deficit
// needs; a candidate that would overshoot the target by more than kOvershoot is only taken as
// the last stroke, when it brings the tone closer to the target than stopping would.
//
// Threshold maps (Webb, Praun, Finkelstein & Hoppe 2002): the level's darkness at the moment each
// texel first falls below 0.5, clamped into the tone interval in which that happened.
//
// Determinism: all random numbers are drawn on one thread in a fixed order; only the scoring
// of the candidates runs in parallel, each candidate's sums are sequential, and the best is
// chosen by (fitness, index). Output is bit-identical for any thread count.

#include <algorithm>
#include <cmath>
#include <numbers>

#include "core/diagnostics.h"
#include "core/parallel.h"
#include "tam/metrics.h"
#include "tam/pool.h"
#include "tam/random.h"
#include "tam/raster.h"
#include "tam/tam.h"

namespace inkpass::tam {
namespace {

// A candidate may overshoot the target by this much and still be an ordinary step: small
// next to the 0.01 tone tolerance, large enough that the last steps need not be exact.
constexpr double kOvershoot = 0.002;
// Candidates per parallel task: scoring one takes under 20 us on average (default TAM), so 4
// keeps task overhead small at the default 100 candidates.
constexpr int kCandidatesPerTask = 4;
// Steps in a row that add (almost) nothing before a target counts as unreachable.
constexpr int kMaxStalledSteps = 200;

struct LevelState {
  int size = 0;
  std::vector<Plane> pyramid;  // [p]: the level's strokes at size >> p; [0] is the TAM image
  // With family_fitness: the same pyramid for the hatch strokes alone and the cross strokes
  // alone ([0], [1]); empty otherwise.
  std::vector<Plane> family[2];
  double tone = 0;  // mean darkness of pyramid[0]
  Plane crossing;   // darkness of the level when each texel fell below 0.5
};

// The images one step's fitness sums over, grouped by size: a candidate is rasterised once
// per size and its footprint read in every image of that size.
struct SizeGroup {
  int size = 0;
  std::ptrdiff_t stride = 0;
  std::vector<const Plane*> images;
  int filled = -1;  // index in `images` of the filled level's TAM image, -1 if absent
};

struct Score {
  double fitness = 0;
  double added = 0;  // darkness the candidate adds to the filled level's TAM image
};

class Generator {
 public:
  explicit Generator(const TamParams& params)
      : p_(params),
        targets_(resolved_tone_targets(params)),
        levels_(int(params.sizes.size())),
        families_(params.style == StrokeStyle::hatch && params.family_fitness &&
                  params.cross_from_tone < 1),
        rng_(params.seed) {
    state_.resize(size_t(levels_));
    for (int l = 0; l < levels_; ++l) {
      LevelState& s = state_[size_t(l)];
      s.size = p_.sizes[size_t(l)];
      for (int n = s.size; n >= 1; n /= 2) {
        if (n != s.size && (!p_.pyramid || n < p_.pyramid_min_size)) break;
        s.pyramid.emplace_back(n, n).fill(1.0f);
      }
      if (families_)
        for (auto& f : s.family)
          for (const Plane& q : s.pyramid) f.emplace_back(q.width(), q.height()).fill(1.0f);
      s.crossing = Plane(s.size, s.size);
      s.crossing.fill(-1.0f);
    }
  }

  Tam run() {
    Tam tam;
    tam.params = p_;
    tam.targets = targets_;
    const int tones = p_.tones;
    for (int t = 0; t < tones; ++t) {
      if (p_.order == GenerationOrder::coarse_first) {
        for (int l = 0; l < levels_; ++l) fill_with_new_strokes(t, l, l);
      } else {
        fill_with_new_strokes(t, levels_ - 1, levels_ - 1);
        for (int l = levels_ - 2; l >= 0; --l) {
          fill_from_finer_level(t, l);
          fill_with_new_strokes(t, l, l);  // only if the finer level's strokes were not enough
        }
      }
      auto& column = tam.images.emplace_back();
      auto& measured = tam.measured_tone.emplace_back();
      for (int l = 0; l < levels_; ++l) {
        column.push_back(state_[size_t(l)].pyramid[0]);
        measured.push_back(mean_darkness(column.back()));
      }
    }
    for (int l = 0; l < levels_; ++l) tam.threshold.push_back(threshold_map(tam, l));
    tam.strokes = std::move(strokes_);
    return tam;
  }

 private:
  // The deficit-limited range of a new stroke's length (fraction of the width) or radius.
  double max_extent(int level, double deficit) const {
    const double n = state_[size_t(level)].size;
    const double area_px = std::max(deficit, 0.0) * n * n;
    if (p_.style == StrokeStyle::stipple)
      return std::clamp(std::sqrt(area_px / std::numbers::pi), p_.radius_min_px, p_.radius_max_px);
    const double w = p_.width_px;
    const double length_px = (area_px - std::numbers::pi * w * w / 4) / w;  // minus the caps
    return std::clamp(length_px / n, p_.length_min, p_.length_max);
  }

  // 1 for a cross stroke, 0 for a hatch stroke (whichever direction it is nearer to).
  int family_of(const StrokeShape& s) const {
    const double a = p_.angle_deg * std::numbers::pi / 180;
    const double c = p_.cross_angle_deg * std::numbers::pi / 180;
    const double along_cross = std::abs(s.dir_x * std::cos(c) + s.dir_y * std::sin(c));
    const double along_hatch = std::abs(s.dir_x * std::cos(a) + s.dir_y * std::sin(a));
    return along_cross > along_hatch ? 1 : 0;
  }

  // All candidates of one step are of one family (hatch and cross strokes alternate).
  std::vector<StrokeShape> new_candidates(int level, double deficit) {
    const int count = p_.candidates;
    const auto pts = p_.pool == CandidatePool::stratified ? multi_jittered(count, rng_)
                                                          : uniform_points(count, rng_);
    std::vector<StrokeShape> shapes(static_cast<size_t>(count));
    const double hi = max_extent(level, deficit);
    bool cross = false;
    if (p_.style == StrokeStyle::hatch && state_[size_t(level)].tone >= p_.cross_from_tone)
      cross = (cross_steps_ % 2) == 1;
    for (int i = 0; i < count; ++i) {
      StrokeShape& s = shapes[size_t(i)];
      s.x = pts[size_t(i)][0];
      s.y = pts[size_t(i)][1];
      if (p_.style == StrokeStyle::stipple) {
        s.length = 0;
        s.half_width_px = rng_.uniform(p_.radius_min_px, hi);
        continue;
      }
      const double base = cross ? p_.cross_angle_deg : p_.angle_deg;
      const double angle =
          (base + rng_.uniform(-p_.angle_jitter_deg, p_.angle_jitter_deg)) * std::numbers::pi / 180;
      s.dir_x = std::cos(angle);
      s.dir_y = std::sin(angle);
      s.length = rng_.uniform(p_.length_min, hi);
      s.half_width_px = 0.5 * p_.width_px;
    }
    return shapes;
  }

  // The images the fitness of a step sums over, when it fills `level` and draws into levels
  // [first, last]: their pyramids, and with family_fitness those of the candidates' family.
  std::vector<SizeGroup> size_groups(int level, int first, int last, int family) const {
    std::vector<SizeGroup> groups;
    auto add = [&](const Plane& image, bool filled) {
      auto g = std::find_if(groups.begin(), groups.end(),
                            [&](const SizeGroup& x) { return x.size == image.width(); });
      if (g == groups.end()) {
        groups.push_back({image.width(), image.stride(), {}, -1});
        g = groups.end() - 1;
      }
      if (filled) g->filled = int(g->images.size());
      g->images.push_back(&image);
    };
    for (int l = first; l <= last; ++l) {
      const LevelState& s = state_[size_t(l)];
      for (size_t q = 0; q < s.pyramid.size(); ++q) add(s.pyramid[q], l == level && q == 0);
      if (families_)
        for (const Plane& image : s.family[family]) add(image, false);
    }
    return groups;
  }

  double nominal_size(const StrokeShape& s) const {
    if (p_.style == StrokeStyle::stipple)
      return std::numbers::pi * s.half_width_px * s.half_width_px;
    return s.length;
  }

  std::vector<Score> score(const std::vector<StrokeShape>& shapes,
                           const std::vector<SizeGroup>& groups) const {
    std::vector<Score> scores(shapes.size());
    parallel_rows(0, int(shapes.size()), kCandidatesPerTask, [&](int i0, int i1) {
      Footprint fp;
      for (int i = i0; i < i1; ++i) {
        double total = 0, added = 0;
        for (const SizeGroup& g : groups) {
          rasterize(shapes[size_t(i)], g.size, g.stride, fp);
          const double inv_area = 1.0 / (double(g.size) * g.size);
          for (size_t k = 0; k < g.images.size(); ++k) {
            const float* base = g.images[k]->data();
            double sum = 0;
            for (size_t f = 0; f < fp.size(); ++f)
              sum += double(base[fp.offset[f]]) * double(fp.coverage[f]);
            sum *= inv_area;
            total += sum;
            if (int(k) == g.filled) added = sum;
          }
        }
        scores[size_t(i)] = {total / nominal_size(shapes[size_t(i)]), added};
      }
    });
    return scores;
  }

  // Praun's choice with the tone guard: the fittest candidate that does not overshoot;
  // failing that, the one that lands closest to the target if it improves on stopping.
  // Returns the index and whether filling should stop after it (-1: stop now).
  std::pair<int, bool> choose(const std::vector<Score>& scores, double deficit) const {
    int best = -1;
    for (size_t i = 0; i < scores.size(); ++i) {
      if (scores[i].added > deficit + kOvershoot) continue;
      if (best < 0 || scores[i].fitness > scores[size_t(best)].fitness) best = int(i);
    }
    if (best >= 0) return {best, false};
    int closest = -1;
    for (size_t i = 0; i < scores.size(); ++i) {
      const double miss = std::abs(deficit - scores[i].added);
      if (closest < 0 || miss < std::abs(deficit - scores[size_t(closest)].added)) closest = int(i);
    }
    if (closest >= 0 && std::abs(deficit - scores[size_t(closest)].added) < deficit)
      return {closest, true};
    return {-1, true};
  }

  // Draws a stroke into levels [first, last], every pyramid level of each.
  void draw(const StrokeShape& shape, int first, int last) {
    Footprint fp;
    const int family = families_ ? family_of(shape) : 0;
    for (int l = first; l <= last; ++l) {
      LevelState& s = state_[size_t(l)];
      for (size_t q = 0; q < s.pyramid.size(); ++q) {
        Plane& image = s.pyramid[q];
        rasterize(shape, image.width(), image.stride(), fp);
        if (families_) composite(fp, s.family[family][q]);
        if (q > 0) {
          composite(fp, image);
          continue;
        }
        float* base = image.data();
        float* crossing = s.crossing.data();
        double added = 0;
        std::vector<std::int32_t> crossed;
        for (size_t f = 0; f < fp.size(); ++f) {
          const float before = base[fp.offset[f]];
          const float after = before * (1.0f - fp.coverage[f]);
          added += double(before) - double(after);
          base[fp.offset[f]] = after;
          if (before >= 0.5f && after < 0.5f) crossed.push_back(fp.offset[f]);
        }
        s.tone += added / (double(s.size) * s.size);
        for (std::int32_t o : crossed) crossing[o] = float(s.tone);
      }
    }
  }

  void record(const StrokeShape& shape, int tone, int first, int last) {
    Stroke& stroke = strokes_.emplace_back();
    stroke.shape = shape;
    stroke.first_tone.assign(size_t(levels_), p_.tones);
    for (int l = first; l <= last; ++l) stroke.first_tone[size_t(l)] = tone;
  }

  void note_step(int level, double added) {
    if (p_.style == StrokeStyle::hatch && state_[size_t(level)].tone - added >= p_.cross_from_tone)
      ++cross_steps_;
    stalled_ = added < 1e-9 ? stalled_ + 1 : 0;
  }

  void fail_unreachable(int tone, int level) const {
    fail_usage("tam-unreachable",
               "TAM tone " + std::to_string(tone) + " (target " +
                   std::to_string(targets_[size_t(tone)]) + ") cannot be reached at size " +
                   std::to_string(state_[size_t(level)].size) + ": strokes no longer add darkness");
  }

  // Fills `level` to the tone's target with new strokes, each drawn into [level, last level]:
  // for coarse_first `first` = level; for fine_first's finest level too (it is the last).
  void fill_with_new_strokes(int tone, int level, int first) {
    const double target = targets_[size_t(tone)];
    const int last = levels_ - 1;
    const std::vector<SizeGroup> groups[2] = {size_groups(level, first, last, 0),
                                              size_groups(level, first, last, 1)};
    stalled_ = 0;
    while (state_[size_t(level)].tone < target - kOvershoot) {
      const double deficit = target - state_[size_t(level)].tone;
      const auto shapes = new_candidates(level, deficit);
      const auto scores = score(shapes, groups[families_ ? family_of(shapes[0]) : 0]);
      const auto [pick, stop] = choose(scores, deficit);
      if (pick < 0) break;
      draw(shapes[size_t(pick)], first, last);
      record(shapes[size_t(pick)], tone, first, last);
      note_step(level, scores[size_t(pick)].added);
      if (stop) break;
      if (stalled_ > kMaxStalledSteps) fail_unreachable(tone, level);
    }
  }

  // fine_first: fill `level` with strokes the next finer level has in this column and this
  // level lacks, chosen by the same fitness over this level's pyramid.
  void fill_from_finer_level(int tone, int level) {
    const double target = targets_[size_t(tone)];
    std::vector<size_t> pool;
    for (size_t i = 0; i < strokes_.size(); ++i) {
      const Stroke& s = strokes_[i];
      if (s.in_image(tone, level + 1) && !s.in_image(tone, level)) pool.push_back(i);
    }
    const std::vector<SizeGroup> groups[2] = {size_groups(level, level, level, 0),
                                              size_groups(level, level, level, 1)};
    while (!pool.empty() && state_[size_t(level)].tone < target - kOvershoot) {
      const double deficit = target - state_[size_t(level)].tone;
      // A random subset of `candidates` strokes from the pool (all of them if fewer).
      const size_t count = std::min(pool.size(), size_t(p_.candidates));
      for (size_t i = 0; i < count; ++i)
        std::swap(pool[i], pool[i + rng_.below(std::uint32_t(pool.size() - i))]);
      // Pool strokes are of both families: each is scored against its own family's pyramid.
      std::vector<StrokeShape> shapes;
      for (size_t i = 0; i < count; ++i) shapes.push_back(strokes_[pool[i]].shape);
      std::vector<Score> scores(shapes.size());
      for (int family = 0; family < (families_ ? 2 : 1); ++family) {
        std::vector<StrokeShape> of_family;
        std::vector<size_t> index;
        for (size_t i = 0; i < shapes.size(); ++i)
          if (!families_ || family_of(shapes[i]) == family) {
            of_family.push_back(shapes[i]);
            index.push_back(i);
          }
        const auto part = score(of_family, groups[family]);
        for (size_t i = 0; i < part.size(); ++i) scores[index[i]] = part[i];
      }
      const auto [pick, stop] = choose(scores, deficit);
      if (pick < 0 || scores[size_t(pick)].added < 1e-9) break;
      const size_t chosen = pool[size_t(pick)];
      draw(strokes_[chosen].shape, level, level);
      strokes_[chosen].first_tone[size_t(level)] = tone;
      pool.erase(pool.begin() + pick);
      if (stop) break;
    }
  }

  Plane threshold_map(const Tam& tam, int level) const {
    const LevelState& s = state_[size_t(level)];
    Plane thr(s.size, s.size);
    for (int y = 0; y < s.size; ++y) {
      for (int x = 0; x < s.size; ++x) {
        float value = 1.0f;  // never darker than 0.5: on only at full darkness
        for (int t = 0; t < p_.tones; ++t) {
          if (tam.images[size_t(t)][size_t(level)].at(x, y) >= 0.5f) continue;
          const float lo = t == 0 ? 0.0f : float(tam.measured_tone[size_t(t - 1)][size_t(level)]);
          const float hi = float(tam.measured_tone[size_t(t)][size_t(level)]);
          const float above_lo = std::nextafter(lo, 2.0f);
          value = above_lo > hi ? hi : std::clamp(s.crossing.at(x, y), above_lo, hi);
          break;
        }
        thr.at(x, y) = value;
      }
    }
    return thr;
  }

  const TamParams& p_;
  std::vector<double> targets_;
  int levels_;
  bool families_;  // family_fitness in force (hatching with cross strokes)
  Pcg32 rng_;
  std::vector<LevelState> state_;
  std::vector<Stroke> strokes_;
  int cross_steps_ = 0;
  int stalled_ = 0;
};

}  // namespace

Tam generate_tam(const TamParams& params) {
  validate(params);
  return Generator(params).run();
}

}  // namespace inkpass::tam
