#include "tam/folder.h"

#include <cstdio>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "core/diagnostics.h"
#include "io/atomic_file.h"
#include "io/image_io.h"
#include "tam/metrics.h"
#include "tam/version.h"

namespace inkpass::tam {
namespace fs = std::filesystem;

namespace {
// tam.json is a few kB; a manifest larger than this is not one.
constexpr uintmax_t kMaxManifestBytes = 4 << 20;

// A file named by the manifest: a plain name inside the folder, never a path out of it.
fs::path image_path(const fs::path& dir, const std::string& manifest, const std::string& name) {
  const bool plain = !name.empty() && name.find('/') == std::string::npos &&
                     name.find('\0') == std::string::npos && name != "." && name != "..";
  if (!plain) {
    fail_malformed(manifest, "tam-manifest",
                   "image file '" + name + "' is not a file name inside the TAM folder");
  }
  return dir / name;
}

int small_int(const nlohmann::json& entry, const char* key, int lo, int hi,
              const std::string& manifest) {
  const nlohmann::json& v = entry.at(key);
  if (!v.is_number_integer() || v.get<int64_t>() < lo || v.get<int64_t>() > hi) {
    fail_malformed(manifest, "tam-manifest",
                   std::string("\"") + key + "\" must be an integer from " + std::to_string(lo) +
                       " to " + std::to_string(hi) + ", got " + v.dump());
  }
  return int(v.get<int64_t>());
}
}  // namespace

Tam read_tam_folder(const fs::path& dir) {
  const std::string manifest_path = (dir / "tam.json").string();
  std::error_code ec;
  const uintmax_t bytes = fs::file_size(manifest_path, ec);
  std::ifstream in(manifest_path, std::ios::binary);
  if (ec || !in) {
    fail_usage("tam-dir", "cannot open " + manifest_path,
               "write one with inkpass tam -o " + dir.string());
  }
  if (bytes > kMaxManifestBytes)
    fail_malformed(manifest_path, "tam-manifest", "larger than 4 MiB: not a TAM manifest");
  const nlohmann::json manifest = nlohmann::json::parse(in, nullptr, false);
  if (manifest.is_discarded() || !manifest.is_object() || !manifest.contains("images") ||
      !manifest["images"].is_array())
    fail_malformed(manifest_path, "tam-manifest", "not a TAM manifest (tam.json with \"images\")");

  Tam tam;
  auto read_plane = [&](const nlohmann::json& entry, int size) {
    if (!entry.contains("file") || !entry["file"].is_string())
      fail_malformed(manifest_path, "tam-manifest", "an image entry has no \"file\"");
    const std::string file =
        image_path(dir, manifest_path, entry["file"].get<std::string>()).string();
    io::ReadOptions options;
    options.input_colorspace = "Raw";  // TAM images are data: 1 = paper, 0 = ink
    options.limits.max_width = options.limits.max_height = size;
    Image image = io::read_image(file, options);
    if (image.width() != size || image.height() != size || image.channels().empty())
      fail_malformed(file, "tam-image",
                     "expected a " + std::to_string(size) + "x" + std::to_string(size) + " image");
    return std::move(image.channels().front().plane);
  };
  try {
    // First the shape: how many tones, and the size of each level, all bounded.
    int tones = 0;
    std::map<int, int> sizes;  // level -> size
    constexpr int kMaxLevels = 16, kMaxIndex = 1024, kMaxImageSize = 1 << 16;
    for (const auto& e : manifest["images"]) {
      if (!e.is_object()) fail_malformed(manifest_path, "tam-manifest", "an entry is no object");
      tones = std::max(tones, small_int(e, "tone", 0, kMaxIndex, manifest_path) + 1);
      const int level = small_int(e, "level", 0, kMaxLevels - 1, manifest_path);
      const int size = small_int(e, "size", 1, kMaxImageSize, manifest_path);
      if (!sizes.emplace(level, size).second && sizes[level] != size)
        fail_malformed(manifest_path, "tam-manifest",
                       "level " + std::to_string(level) + " has two sizes");
    }
    if (sizes.empty() || sizes.begin()->first != 0 ||
        int(sizes.size()) != sizes.rbegin()->first + 1)
      fail_malformed(manifest_path, "tam-manifest", "tam.json must list levels 0..n-1");
    tam.params.tones = tones;
    tam.params.sizes.clear();
    for (const auto& entry : sizes) tam.params.sizes.push_back(entry.second);
    tam.params.tone_targets.clear();
    if (const auto errors = tam_param_errors(tam.params); !errors.empty())
      fail_malformed(manifest_path, "tam-manifest", errors.front());

    // Then the images, each (tone, level) exactly once.
    tam.images.assign(size_t(tones), std::vector<Plane>(sizes.size()));
    tam.measured_tone.assign(size_t(tones), std::vector<double>(sizes.size(), -1.0));
    for (const auto& e : manifest["images"]) {
      const size_t t = size_t(e["tone"].get<int>()), l = size_t(e["level"].get<int>());
      if (tam.measured_tone[t][l] >= 0)
        fail_malformed(manifest_path, "tam-manifest", "a tone and level is listed twice");
      const double measured = e.at("measured_tone").get<double>();
      if (!(measured >= 0 && measured <= 1))
        fail_malformed(manifest_path, "tam-manifest", "measured_tone must be 0..1");
      tam.images[t][l] = read_plane(e, sizes[int(l)]);
      tam.measured_tone[t][l] = measured;
    }
    for (const auto& tone : tam.measured_tone)
      for (double m : tone)
        if (m < 0)
          fail_malformed(manifest_path, "tam-manifest",
                         "tam.json misses the image of a tone and level");
    if (manifest.contains("threshold_maps")) {
      if (!manifest["threshold_maps"].is_array())
        fail_malformed(manifest_path, "tam-manifest", "\"threshold_maps\" must be a list");
      std::vector<bool> seen(sizes.size(), false);
      tam.threshold.resize(sizes.size());
      for (const auto& e : manifest["threshold_maps"]) {
        if (!e.is_object()) fail_malformed(manifest_path, "tam-manifest", "an entry is no object");
        const int level = small_int(e, "level", 0, int(sizes.size()) - 1, manifest_path);
        if (seen[size_t(level)])
          fail_malformed(manifest_path, "tam-manifest", "a threshold map is listed twice");
        seen[size_t(level)] = true;
        tam.threshold[size_t(level)] = read_plane(e, sizes[level]);
      }
      if (std::find(seen.begin(), seen.end(), false) != seen.end())
        fail_malformed(manifest_path, "tam-manifest", "threshold maps must cover every level");
    }
  } catch (const nlohmann::json::exception& e) {
    fail_malformed(manifest_path, "tam-manifest", std::string("bad entry: ") + e.what());
  }
  return tam;
}

FolderSummary write_tam_folder(const Tam& t, const TamParams& params, const fs::path& dir,
                               const std::string& format, int sheet_tiles,
                               const std::function<void(const fs::path&)>& saved) {
  using nlohmann::json;
  std::vector<fs::path> written;
  try {
    io::WriteOptions image_options, threshold_options;
    image_options.data = threshold_options.data = true;
    image_options.default_type = threshold_options.default_type = io::PixelType::float32;
    threshold_options.bits = 16;  // thresholds are tones: 8 bits would merge neighbouring strokes
    auto write = [&](const Plane& plane, const std::string& name, const io::WriteOptions& opts) {
      Image image(plane.width(), plane.height());
      image.add_channel("Y") = plane;
      image.metadata()["inkpass/tam"] = std::string(kGeneratorVersion);
      const fs::path path = dir / name;
      io::write_image(image, path.string(), opts);
      written.push_back(path);
      saved(path);
    };

    json images = json::array(), thresholds = json::array();
    double max_error = 0, uniformity_sum = 0;
    for (int tone = 0; tone < t.tones(); ++tone) {
      for (int level = 0; level < t.levels(); ++level) {
        const int size = t.size(level);
        const std::string name =
            "tone" + std::to_string(tone) + "_" + std::to_string(size) + "." + format;
        write(t.images[size_t(tone)][size_t(level)], name, image_options);
        const double measured = t.measured_tone[size_t(tone)][size_t(level)];
        const double error = measured - t.targets[size_t(tone)];
        const double u = uniformity(t, tone, level);
        int strokes = 0;
        for (const auto& s : t.strokes) strokes += s.in_image(tone, level) ? 1 : 0;
        max_error = std::max(max_error, std::abs(error));
        uniformity_sum += u;
        images.push_back({{"tone", tone},
                          {"level", level},
                          {"size", size},
                          {"file", name},
                          {"target", t.targets[size_t(tone)]},
                          {"measured_tone", measured},
                          {"tone_error", error},
                          {"uniformity", u},
                          {"uniformity_box_px", uniformity_box_px(t, tone, level)},
                          {"strokes", strokes}});
      }
    }
    for (int level = 0; level < t.levels(); ++level) {
      const std::string name = "threshold_" + std::to_string(t.size(level)) + "." + format;
      write(t.threshold[size_t(level)], name, threshold_options);
      thresholds.push_back({{"level", level}, {"size", t.size(level)}, {"file", name}});
    }
    write(contact_sheet(t, sheet_tiles), "contact_sheet.png", image_options);

    const double mean_uniformity = uniformity_sum / double(t.tones() * t.levels());
    json manifest = {{"format", "inkpass-tam"},
                     {"version", 1},
                     {"generator", kGeneratorVersion},
                     {"hash", tam_hash_hex(tam_params_hash(params))},
                     {"params", tam_params_to_json(params)},
                     {"targets", t.targets},
                     {"pixels", "1 = paper, 0 = ink; tone = 1 - mean"},
                     {"threshold_meaning",
                      "ink where threshold <= tone (Webb et al. 2002); 1 = only at full darkness"},
                     {"images", images},
                     {"threshold_maps", thresholds},
                     {"contact_sheet", "contact_sheet.png"},
                     {"summary",
                      {{"strokes", t.strokes.size()},
                       {"max_tone_error", max_error},
                       {"mean_uniformity", mean_uniformity}}}};
    {
      io::AtomicOutput out(dir / "tam.json");
      std::ofstream file(out.temp_path());
      file << manifest.dump(2) << "\n";
      file.close();
      if (!file) fail_usage("tam-output", "cannot write the manifest into '" + dir.string() + "'");
      out.commit();
    }
    saved(dir / "tam.json");
    return {t.strokes.size(), max_error, mean_uniformity};
  } catch (...) {
    // No partial TAM: remove what this call wrote (the manifest is only ever written last).
    std::error_code ec;
    for (const auto& path : written) fs::remove(path, ec);
    throw;
  }
}

}  // namespace inkpass::tam
