#pragma once
// Tonal Art Maps: Praun, Hoppe, Webb & Finkelstein, "Real-Time Hatching" (SIGGRAPH 2001, §4),
// built as method.md §3 asks: with Praun's image-pyramid fitness and the fixes the paper
// "Hand Drawn Rendering" listed as future work (a stratified candidate pool, an optional
// fine-first order), plus Webb et al. 2002 threshold maps. docs/tam.md has the measurements.
//
// A TAM is a grid of hatch images, tone t = 0 (lightest) .. tones-1 by level l (mip sizes,
// coarse to fine). Pixel values: 1 = paper white, 0 = ink. Tone value = mean darkness
// (1 - mean pixel), in [0, 1]. Properties every generated TAM has (tests/tam/):
//   nesting      every stroke of (t, l) is in every (t' >= t, l' >= l), at the same place;
//   width        strokes are width_px wide at every level (finer levels get more strokes);
//   torus        strokes wrap around the edges: each image tiles without a seam;
//   tone         |measured_tone[t][l] - target[t]| <= 0.01 for the default style.
//
// Use from the compositor's Hatch node:
//
//   TamParams params = tam_params_from_json(node_params);  // strict: unknown keys are errors
//   std::shared_ptr<const Tam> tam = cached_tam(params);   // generated once per process
//   const Plane& image = tam->images[tone][level];         // blend two tones x two levels, or:
//   const Plane& thr = tam->threshold[level];              // ink where thr(x) <= wanted tone
//
// Threshold maps (Webb 2002): in a nested black-and-white TAM each texel turns on at one tone.
// threshold[l](x) is the level's mean darkness at the moment texel x first became darker than
// 0.5 during generation (1 where it never does), so `thr(x) <= measured_tone[t][l]` reproduces
// image (t, l) thresholded at 0.5 exactly, and any tone between two images gives the strokes
// that were drawn up to that darkness: continuous tone from one lookup.
//
// Errors: every function that takes TamParams throws Failure (ExitCode::usage, code
// "tam-param") with every problem in one line when they are invalid.
// Threads: generate_tam evaluates candidates in parallel (TBB, core/parallel.h); the result
// is bit-identical for a seed on any thread count. cached_tam is thread-safe.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "core/image.h"

namespace inkpass::tam {

enum class StrokeStyle { hatch, stipple };
// coarse_first: Praun's order (coarsest level first; a stroke placed at level l is drawn at
// every finer level too). fine_first: the order the paper proposed (finest level first; each
// coarser level takes a subset of the strokes of the level below it).
enum class GenerationOrder { coarse_first, fine_first };
// stratified: the candidates of one step are spread evenly over the torus (multi-jittered:
// one per cell of an m x n grid and one per row and column stratum); random: uniform.
enum class CandidatePool { stratified, random };

const char* to_string(StrokeStyle style);
const char* to_string(GenerationOrder order);
const char* to_string(CandidatePool pool);

struct TamParams {
  int tones = 6;
  std::vector<int> sizes = {32, 64, 128, 256};  // powers of two, increasing (mip levels)
  // Target darkness per tone, increasing, in (0, 0.95]. Empty: `tones` values evenly spaced
  // from lightest_tone to darkest_tone.
  std::vector<double> tone_targets;
  double lightest_tone = 0.10;
  double darkest_tone = 0.75;

  StrokeStyle style = StrokeStyle::hatch;
  // hatch: straight lines of constant pixel width; length as a fraction of the texture width.
  double length_min = 0.3;
  double length_max = 1.0;
  double width_px = 1.5;
  double angle_deg = 0;         // 0 = along +x; positive turns towards +y (image rows go down)
  double angle_jitter_deg = 4;  // each stroke's angle is angle_deg +- up to this
  // Once the image being filled is this dark, strokes alternate with cross strokes at
  // cross_angle_deg (+- the same jitter); 1 = never.
  double cross_from_tone = 0.4;
  double cross_angle_deg = 90;
  // stipple: round dots of these radii, in pixels at every level.
  double radius_min_px = 0.8;
  double radius_max_px = 1.5;

  int candidates = 100;  // candidate strokes per step; the best one is kept
  bool pyramid = true;   // Praun's fitness over an image pyramid of each image (false: the paper)
  // With cross-hatching, also score each candidate over the pyramid of its own family's
  // strokes (hatch or cross) alone, so that each layer of hatching is even by itself.
  bool family_fitness = true;
  int pyramid_min_size = 8;  // coarsest pyramid image, in pixels
  CandidatePool pool = CandidatePool::stratified;
  GenerationOrder order = GenerationOrder::coarse_first;
  std::uint64_t seed = 1;

  bool operator==(const TamParams&) const = default;
};

// One stroke, in texture coordinates on the unit torus.
struct StrokeShape {
  double x = 0, y = 0;          // centre, [0, 1)
  double dir_x = 1, dir_y = 0;  // unit direction of a line
  double length = 0;            // line length, fraction of the texture width; 0 for a dot
  double half_width_px = 0.5;   // half the line width, or the dot's radius, in pixels
};

struct Stroke {
  StrokeShape shape;
  // Per level: the lightest tone whose image at that level holds the stroke (`tones`: none).
  // Never increases from a level to the next finer one (nesting).
  std::vector<int> first_tone;
  bool in_image(int tone, int level) const { return tone >= first_tone[size_t(level)]; }
};

struct Tam {
  TamParams params;
  std::vector<double> targets;                     // [tone], resolved
  std::vector<std::vector<Plane>> images;          // [tone][level], 1 = paper, 0 = ink
  std::vector<Plane> threshold;                    // [level], Webb threshold maps
  std::vector<std::vector<double>> measured_tone;  // [tone][level], 1 - mean(image)
  std::vector<Stroke> strokes;                     // every stroke, in the order drawn

  int tones() const { return int(images.size()); }
  int levels() const { return int(params.sizes.size()); }
  int size(int level) const { return params.sizes[size_t(level)]; }
};

// Every problem with the parameters, one sentence each; empty when they are valid.
std::vector<std::string> tam_param_errors(const TamParams& params);
// Throws Failure(usage, "tam-param") naming every problem, in one line.
void validate(const TamParams& params);
// The target darkness of each tone (tone_targets, or the evenly spaced default).
std::vector<double> resolved_tone_targets(const TamParams& params);

// JSON with the keys of TamParams ("tones", "sizes", "style": "hatch"|"stipple", "pool":
// "stratified"|"random", "order": "coarse-first"|"fine-first", ...). Missing keys keep
// their defaults; unknown keys, wrong types and invalid values throw Failure(usage) naming
// them. The result is validated.
TamParams tam_params_from_json(const nlohmann::json& json);
// Every key, defaults included (the canonical form that is hashed).
nlohmann::json tam_params_to_json(const TamParams& params);

// Hash of the canonical JSON and the generator version: equal parameters, equal TAM.
std::uint64_t tam_params_hash(const TamParams& params);
// The hash as 16 hex digits (tam.json's "hash", the disk cache's file names).
std::string tam_hash_hex(std::uint64_t hash);

// Generates the TAM (seconds for the default on 2 cores).
Tam generate_tam(const TamParams& params);

// The process-wide cache: the first call for some parameters generates the TAM, later
// calls (from any thread) share it; concurrent first calls generate it once.
std::shared_ptr<const Tam> cached_tam(const TamParams& params);
// Also keep generated TAMs in this folder (one binary file per hash; made when first needed)
// and load them from there in later processes; an empty path switches the disk cache off
// (the library's default; the command line's is the user's cache folder, --tam-cache).
// Unwritable folders and damaged files only cost a regeneration.
void set_tam_disk_cache(const std::filesystem::path& dir);
void clear_tam_memory_cache();

}  // namespace inkpass::tam
