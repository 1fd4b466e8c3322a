// inkpass tam -o DIR: generates a Tonal Art Map (Praun et al. 2001 §4 with the pyramid
// fitness and a stratified candidate pool, method.md §3; src/tam/tam.h) and writes one image
// per (tone, level), one Webb et al. 2002 threshold map per level, a contact sheet and a JSON
// manifest with the parameters and every image's measured tone. Parameters come from flags
// or a JSON file (--params; flags override it) and are validated before anything is written;
// every file is written atomically and the manifest last, so a TAM folder with a manifest is
// complete.

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "app/commands.h"
#include "core/diagnostics.h"
#include "tam/folder.h"
#include "tam/tam.h"

namespace inkpass::app {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct Options {
  std::string output;
  std::string params_file;
  std::string format = "png";
  int sheet_tiles = 1;
  // Flags that set a TAM parameter, by its JSON key; only those given are applied.
  json flags = json::object();
};

json read_params_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) fail_usage("tam-params-file", "cannot read the parameter file '" + path + "'");
  try {
    return json::parse(in, nullptr, true, /*ignore_comments=*/true);
  } catch (const json::exception& e) {
    fail_usage("tam-params-file", "'" + path + "' is not valid JSON: " + e.what());
  }
}

// Makes sure DIR exists (creating it) and takes files, before any work is done.
bool prepare_output_dir(const fs::path& dir) {
  std::error_code ec;
  const bool existed = fs::exists(dir, ec);
  if (existed && !fs::is_directory(dir, ec))
    fail_usage("tam-output", "'" + dir.string() + "' exists and is not a folder");
  if (!existed && !fs::create_directories(dir, ec))
    fail_usage("tam-output", "cannot create the folder '" + dir.string() + "': " + ec.message());
  const fs::path probe = dir / (".inkpass-probe-" + std::to_string(::getpid()));
  std::ofstream(probe).put('x');
  if (!fs::exists(probe, ec)) {
    if (!existed) fs::remove(dir, ec);
    fail_usage("tam-output", "cannot write into the folder '" + dir.string() + "'");
  }
  fs::remove(probe, ec);
  return !existed;
}

int run_tam(const Options& o) {
  if (o.format != "png" && o.format != "exr")
    fail_usage("tam-format", "unknown image format '" + o.format + "' (choose png or exr)");
  json j = o.params_file.empty() ? json::object() : read_params_file(o.params_file);
  if (!j.is_object())
    fail_usage("tam-params-file", "'" + o.params_file + "' must hold a JSON object");
  for (const auto& [key, value] : o.flags.items()) j[key] = value;
  const tam::TamParams params = tam::tam_params_from_json(j);

  const fs::path dir = o.output;
  const bool created = prepare_output_dir(dir);
  try {
    const auto start = std::chrono::steady_clock::now();
    const tam::Tam t = tam::generate_tam(params);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

    const tam::FolderSummary summary = tam::write_tam_folder(
        t, params, dir, o.format, o.sheet_tiles,
        [](const fs::path& path) { std::cout << "Saved: '" << path.string() << "'\n"; });
    const double max_error = summary.max_tone_error, mean_uniformity = summary.mean_uniformity;
    std::fprintf(stderr,
                 "inkpass tam: %d tones x %d levels, %zu strokes in %.2f s; largest tone error "
                 "%.4f, mean uniformity (local tone std) %.4f\n",
                 t.tones(), t.levels(), t.strokes.size(), seconds, max_error, mean_uniformity);
    if (max_error > 0.01)
      std::fprintf(stderr,
                   "inkpass tam: warning: a tone misses its target by %.4f (more than 0.01): "
                   "strokes are too wide or too long for the coarsest level\n",
                   max_error);
  } catch (...) {
    // No partial TAM: write_tam_folder has removed what it wrote; the folder goes too if
    // this run made it.
    std::error_code ec;
    if (created) fs::remove(dir, ec);
    throw;
  }
  return int(ExitCode::ok);
}

}  // namespace

Subcommand add_tam_command(CLI::App& root) {
  auto o = std::make_shared<Options>();
  CLI::App* cli = root.add_subcommand(
      "tam", "Generate a Tonal Art Map (Praun et al. 2001): hatch images per tone and mip level");
  cli->add_option("-o,--output", o->output, "Output folder (created if missing)")->required();
  cli->add_option("--params", o->params_file,
                  "JSON file with TAM parameters (the keys of tam.json's \"params\"); flags "
                  "override it");
  cli->add_option("--format", o->format, "Image files: png (8-bit, thresholds 16-bit) or exr")
      ->capture_default_str();
  cli->add_option("--sheet-tiles", o->sheet_tiles,
                  "Copies of each image per side on the contact sheet (2+ shows the wrap)")
      ->check(CLI::Range(1, 4))
      ->capture_default_str();

  // Each parameter flag writes its value under the TAM parameter's JSON key, so flags and
  // files are validated by one parser with one set of messages.
  auto number = [&](const std::string& flag, const std::string& key, const std::string& help) {
    cli->add_option_function<double>(
        flag, [o, key](double v) { o->flags[key] = v; }, help);
  };
  auto integer = [&](const std::string& flag, const std::string& key, const std::string& help) {
    cli->add_option_function<long long>(
        flag, [o, key](long long v) { o->flags[key] = v; }, help);
  };
  auto text = [&](const std::string& flag, const std::string& key, const std::string& help) {
    cli->add_option_function<std::string>(
        flag, [o, key](const std::string& v) { o->flags[key] = v; }, help);
  };
  integer("--tones", "tones", "Number of tones (default 6)");
  cli->add_option_function<std::vector<long long>>(
         "--sizes", [o](const std::vector<long long>& v) { o->flags["sizes"] = v; },
         "Mip sizes, coarse to fine, powers of two (default 32,64,128,256)")
      ->delimiter(',');
  cli->add_option_function<std::vector<double>>(
         "--targets", [o](const std::vector<double>& v) { o->flags["tone_targets"] = v; },
         "Tone targets (mean darkness), one per tone, increasing (default: evenly spaced)")
      ->delimiter(',');
  number("--lightest", "lightest_tone", "Darkness of tone 0 when no --targets (default 0.10)");
  number("--darkest", "darkest_tone", "Darkness of the last tone when no --targets (default 0.75)");
  text("--style", "style", "Strokes: hatch (lines) or stipple (dots)");
  number("--length-min", "length_min", "Shortest line, fraction of the texture width (0.3)");
  number("--length-max", "length_max", "Longest line, fraction of the texture width (1.0)");
  number("--width-px", "width_px", "Line width in pixels, the same at every level (1.5)");
  number("--angle", "angle_deg", "Hatching angle in degrees, 0 = horizontal (0)");
  number("--jitter", "angle_jitter_deg", "Angle jitter, +- degrees (4)");
  number("--cross-from", "cross_from_tone",
         "Darkness at which cross-hatching begins, 1 = never (0.4)");
  number("--cross-angle", "cross_angle_deg", "Cross-hatching angle in degrees (90)");
  number("--radius-min", "radius_min_px", "Smallest stipple dot radius in pixels (0.8)");
  number("--radius-max", "radius_max_px", "Largest stipple dot radius in pixels (1.5)");
  integer("--candidates", "candidates", "Candidate strokes per step (100)");
  cli->add_flag_function(
      "--no-pyramid", [o](std::int64_t) { o->flags["pyramid"] = false; },
      "Fitness on the images alone, without Praun's image pyramid (the paper's method)");
  cli->add_flag_function(
      "--no-family-fitness", [o](std::int64_t) { o->flags["family_fitness"] = false; },
      "Score cross strokes only by Praun's sum, not also against their own family's strokes");
  integer("--pyramid-min-size", "pyramid_min_size", "Coarsest pyramid image in pixels (8)");
  text("--pool", "pool", "Candidate positions: stratified (multi-jittered) or random");
  text("--order", "order", "coarse-first (Praun) or fine-first (the paper's proposal)");
  cli->add_option_function<unsigned long long>(
      "--seed", [o](unsigned long long v) { o->flags["seed"] = v; }, "Random seed (1)");
  return {cli, [o] { return run_tam(*o); }};
}

}  // namespace inkpass::app
