#include "io/color.h"

#include <OpenColorIO/OpenColorIO.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <functional>
#include <limits>
#include <map>
#include <mutex>

#include "core/diagnostics.h"
#include "core/parallel.h"

namespace OCIO = OCIO_NAMESPACE;

namespace inkpass::io {
namespace fs = std::filesystem;

struct ColorTransform::Impl {
  OCIO::ConstCPUProcessorRcPtr cpu;
  bool noop = false;
  bool crosstalk = true;
  mutable std::once_flag codes_once;
  mutable std::unique_ptr<const DisplayCodes8> codes;
};

ColorTransform make_color_transform(std::shared_ptr<const ColorTransform::Impl> impl) {
  ColorTransform t;
  t.impl_ = std::move(impl);
  return t;
}

namespace {
std::mutex g_mutex;
std::string g_override;
OCIO::ConstConfigRcPtr g_config;
ColorConfigInfo g_info;
std::map<std::string, std::shared_ptr<const ColorTransform::Impl>> g_processors;

[[noreturn]] void fail_config(const std::string& path, const std::string& message,
                              std::string hint = {}) {
  throw Failure({Severity::error, "color-config", message, {path}, std::move(hint)},
                ExitCode::usage);
}

fs::path executable_dir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path() : exe.parent_path();
}

// The bundled config: installed beside the binary (<prefix>/share/inkpass/ocio), else the
// source tree the binary was built from.
std::string bundled_config_path() {
  const fs::path installed = executable_dir() / ".." / "share" / "inkpass" / "ocio" / "config.ocio";
  std::error_code ec;
  if (fs::is_regular_file(installed, ec)) return fs::weakly_canonical(installed, ec).string();
  return INKPASS_BUNDLED_OCIO_CONFIG;
}

// Caller holds g_mutex.
const OCIO::ConstConfigRcPtr& config_locked() {
  if (g_config) return g_config;
  std::string path, origin;
  if (!g_override.empty()) {
    path = g_override;
    origin = "--colorconfig";
  } else if (const char* env = std::getenv("OCIO"); env && *env) {
    path = env;
    origin = "$OCIO";
  } else {
    path = bundled_config_path();
    origin = "bundled";
  }
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) {
    fail_config(path, "OCIO config not found (from " + origin + ")",
                "pass --colorconfig FILE, set $OCIO, or unset it to use the bundled config");
  }
  try {
    g_config = OCIO::Config::CreateFromFile(path.c_str());
    g_config->validate();
  } catch (const OCIO::Exception& e) {
    g_config.reset();
    fail_config(path, std::string("OCIO config does not load: ") + e.what());
  }
  g_info = {};
  g_info.path = path;
  g_info.origin = origin;
  for (int i = 0; i < g_config->getNumColorSpaces(); ++i)
    g_info.colorspaces.emplace_back(g_config->getColorSpaceNameByIndex(i));
  for (int i = 0; i < g_config->getNumDisplays(); ++i)
    g_info.displays.emplace_back(g_config->getDisplay(i));
  g_info.default_display = g_config->getDefaultDisplay();
  return g_config;
}

std::string join(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "'" : ", '") + n + "'";
  return out;
}

std::shared_ptr<const ColorTransform::Impl> compile(
    const std::string& key,
    const std::function<OCIO::ConstProcessorRcPtr(const OCIO::ConstConfigRcPtr&)>& build) {
  std::lock_guard lock(g_mutex);
  const auto& config = config_locked();
  if (auto it = g_processors.find(key); it != g_processors.end()) return it->second;
  auto impl = std::make_shared<ColorTransform::Impl>();
  OCIO::ConstProcessorRcPtr processor = build(config);
  impl->noop = processor->isNoOp();
  impl->crosstalk = processor->hasChannelCrosstalk();
  impl->cpu = processor->getOptimizedCPUProcessor(OCIO::BIT_DEPTH_F32, OCIO::BIT_DEPTH_F32,
                                                  OCIO::OPTIMIZATION_DEFAULT);
  g_processors.emplace(key, impl);
  return impl;
}

void require_colorspace(const OCIO::ConstConfigRcPtr& config, const std::string& name) {
  if (!config->getColorSpace(name.c_str())) {
    std::vector<std::string> names;
    for (int i = 0; i < config->getNumColorSpaces(); ++i)
      names.emplace_back(config->getColorSpaceNameByIndex(i));
    throw Failure({Severity::error,
                   "color-space",
                   "unknown OCIO colour space '" + name + "'",
                   {g_info.path},
                   "the config has " + join(names)},
                  ExitCode::usage);
  }
}
}  // namespace

void set_color_config_override(std::string path) {
  std::lock_guard lock(g_mutex);
  g_override = std::move(path);
  g_config.reset();
  g_processors.clear();
}

bool is_known_colorspace(const std::string& name) {
  std::lock_guard lock(g_mutex);
  return config_locked()->getColorSpace(name.c_str()) != nullptr;
}

ColorConfigInfo color_config_info() {
  std::lock_guard lock(g_mutex);
  config_locked();
  return g_info;
}

void ColorTransform::apply_rows(float* r, float* g, float* b, float* a, int width, int rows,
                                std::ptrdiff_t stride) const {
  if (!impl_ || impl_->noop || width <= 0 || rows <= 0) return;
  const auto row_bytes = std::ptrdiff_t(stride * sizeof(float));
  OCIO::PlanarImageDesc desc(r, g, b, a, width, rows, OCIO::BIT_DEPTH_F32, sizeof(float),
                             row_bytes);
  impl_->cpu->apply(desc);
}

void ColorTransform::apply(Plane& r, Plane& g, Plane& b, Plane* alpha) const {
  if (!impl_ || impl_->noop) return;
  const std::ptrdiff_t stride = r.stride();
  parallel_rows(0, r.height(), kDefaultRowsPerTask, [&](int y0, int y1) {
    apply_rows(r.row(y0), g.row(y0), b.row(y0), alpha ? alpha->row(y0) : nullptr, r.width(),
               y1 - y0, stride);
  });
}

bool ColorTransform::is_noop() const {
  return !impl_ || impl_->noop;
}

namespace {

float float_of_ordered(uint32_t key) {
  const uint32_t bits = (key & 0x80000000u) ? key & 0x7fffffffu : ~key;
  float f;
  std::memcpy(&f, &bits, sizeof f);
  return f;
}

// The codes of `inputs` (ordered bit patterns) per channel: channel c of pixel i is input
// inputs[c][i]; the transform's channels do not mix, so each is a function of its own input.
void codes_of(const ColorTransform& t, const std::array<std::vector<uint32_t>, 3>& inputs,
              std::array<std::vector<uint8_t>, 3>& codes) {
  const int n = int(inputs[0].size());
  std::array<std::vector<float>, 3> v;
  for (size_t c = 0; c < 3; ++c) {
    v[c].resize(size_t(n));
    for (int i = 0; i < n; ++i) v[c][size_t(i)] = float_of_ordered(inputs[c][size_t(i)]);
  }
  t.apply_rows(v[0].data(), v[1].data(), v[2].data(), nullptr, n, 1, n);
  for (size_t c = 0; c < 3; ++c) {
    codes[c].resize(size_t(n));
    for (int i = 0; i < n; ++i) codes[c][size_t(i)] = code8(v[c][size_t(i)]);
  }
}

}  // namespace

std::unique_ptr<const DisplayCodes8> DisplayCodes8::of(const ColorTransform& t) {
  auto table = std::make_unique<DisplayCodes8>();
  constexpr uint32_t kLowest = 0x007fffffu;   // ordered -inf
  constexpr uint32_t kHighest = 0xff800000u;  // ordered +inf
  // Bisection for every channel and code at once: step[k] is the least input whose code is
  // >= k, or one past +inf when no input reaches k.
  std::array<std::array<uint64_t, 256>, 3> lo{}, hi{};
  for (auto& c : lo) c.fill(kLowest);
  for (auto& c : hi) c.fill(uint64_t(kHighest) + 1);
  std::array<std::vector<uint32_t>, 3> inputs;
  std::array<std::vector<uint8_t>, 3> codes;
  for (int round = 0; round < 34; ++round) {
    for (size_t c = 0; c < 3; ++c) {
      inputs[c].resize(255);
      for (size_t k = 1; k < 256; ++k)
        inputs[c][k - 1] = uint32_t(std::min<uint64_t>((lo[c][k] + hi[c][k]) / 2, kHighest));
    }
    codes_of(t, inputs, codes);
    for (size_t c = 0; c < 3; ++c)
      for (size_t k = 1; k < 256; ++k) {
        if (lo[c][k] >= hi[c][k]) continue;
        const uint64_t mid = (lo[c][k] + hi[c][k]) / 2;
        if (mid <= kHighest && codes[c][k - 1] >= k)
          hi[c][k] = mid;
        else
          lo[c][k] = mid + 1;
      }
  }
  for (size_t c = 0; c < 3; ++c) {
    auto& ch = table->channels_[c];
    ch.step[0] = 0;
    for (size_t k = 1; k < 256; ++k) {
      if (lo[c][k] != hi[c][k]) return nullptr;  // did not converge: not a step function
      ch.step[k] = uint32_t(hi[c][k]);           // at most one past +inf
      if (ch.step[k] < ch.step[k - 1]) return nullptr;
    }
    ch.step[256] = 0xffffffffu;  // above ordered +inf (0xff800000) and one past it
    ch.bucket_code.resize(65536);
    unsigned k = 0;
    for (uint32_t bucket = 0; bucket < 65536; ++bucket) {
      const uint64_t least = uint64_t(bucket) << 16;
      while (k < 255 && least >= ch.step[k + 1]) ++k;
      ch.bucket_code[bucket] = uint8_t(k);
    }
    // A bucket's inputs have codes from its own bucket_code to the next bucket's (the last
    // bucket holds only NaN patterns, which code() answers before the table).
    for (uint32_t bucket = 0; bucket + 1 < 65536; ++bucket)
      ch.walk = std::max(ch.walk, unsigned(ch.bucket_code[bucket + 1] - ch.bucket_code[bucket]));
  }
  // The steps hold only if each channel's code never falls as its input rises. Checked on
  // every step's neighbours and on 8 inputs in each bucket that finite inputs fall in: any
  // disagreement with the transform and the table is not used.
  std::vector<uint32_t> probe;
  for (size_t c = 0; c < 3; ++c)
    for (size_t k = 1; k < 256; ++k)
      for (int64_t d : {-2, -1, 0, 1})
        probe.push_back(uint32_t(
            std::clamp<int64_t>(int64_t(table->channels_[c].step[k]) + d, kLowest, kHighest)));
  for (uint32_t bucket = kLowest >> 16; bucket <= (kHighest >> 16); ++bucket)
    for (uint32_t i = 0; i < 8; ++i)
      probe.push_back(std::clamp((bucket << 16) + i * 8191u + 4095u, kLowest, kHighest));
  for (size_t c = 0; c < 3; ++c) inputs[c] = probe;
  codes_of(t, inputs, codes);
  for (size_t c = 0; c < 3; ++c)
    for (size_t i = 0; i < probe.size(); ++i)
      if (table->code(int(c), float_of_ordered(probe[i])) != codes[c][i]) return nullptr;
  // NaN inputs: whatever the transform makes of them.
  std::array<std::vector<float>, 3> nan;
  for (auto& v : nan) v.assign(1, std::numeric_limits<float>::quiet_NaN());
  t.apply_rows(nan[0].data(), nan[1].data(), nan[2].data(), nullptr, 1, 1, 1);
  for (size_t c = 0; c < 3; ++c) table->nan_code_[c] = code8(nan[c][0]);
  return table;
}

const DisplayCodes8* ColorTransform::codes8() const {
  if (!impl_) return nullptr;
  std::call_once(impl_->codes_once, [&] {
    if (!impl_->crosstalk) impl_->codes = DisplayCodes8::of(*this);
  });
  return impl_->codes.get();
}

ColorTransform display_transform(const std::string& display, const std::string& view) {
  return make_color_transform(
      compile("display:" + display + "\x1f" + view, [&](const OCIO::ConstConfigRcPtr& config) {
        const std::string d = display.empty() ? config->getDefaultDisplay() : display;
        bool known = false;
        for (int i = 0; i < config->getNumDisplays(); ++i) known |= d == config->getDisplay(i);
        if (!known) {
          throw Failure({Severity::error,
                         "color-display",
                         "unknown OCIO display '" + d + "'",
                         {g_info.path},
                         "the config has displays " + join(g_info.displays)},
                        ExitCode::usage);
        }
        const std::string v = view.empty() ? config->getDefaultView(d.c_str()) : view;
        std::vector<std::string> views;
        for (int i = 0; i < config->getNumViews(d.c_str()); ++i)
          views.emplace_back(config->getView(d.c_str(), i));
        if (std::find(views.begin(), views.end(), v) == views.end()) {
          throw Failure({Severity::error,
                         "color-display",
                         "display '" + d + "' has no view '" + v + "'",
                         {g_info.path},
                         "its views are " + join(views)},
                        ExitCode::usage);
        }
        auto transform = OCIO::DisplayViewTransform::Create();
        transform->setSrc(OCIO::ROLE_SCENE_LINEAR);
        transform->setDisplay(d.c_str());
        transform->setView(v.c_str());
        return config->getProcessor(transform);
      }));
}

ColorTransform colorspace_transform(const std::string& from, const std::string& to) {
  return make_color_transform(
      compile("cs:" + from + "\x1f" + to, [&](const OCIO::ConstConfigRcPtr& config) {
        require_colorspace(config, from);
        require_colorspace(config, to);
        return config->getProcessor(from.c_str(), to.c_str());
      }));
}

ColorTransform to_scene_linear(const std::string& colorspace) {
  return colorspace_transform(colorspace, OCIO::ROLE_SCENE_LINEAR);
}

namespace {
std::string config_text_locked() {
  const char* name = config_locked()->getName();
  return (name && *name ? std::string(name) + " (" + g_info.path + ")" : g_info.path);
}
}  // namespace

Metadata display_record(const std::string& display, const std::string& view) {
  display_transform(display, view);  // the same checks and errors
  std::lock_guard lock(g_mutex);
  const auto& config = config_locked();
  const std::string d = display.empty() ? config->getDefaultDisplay() : display;
  const std::string v = view.empty() ? config->getDefaultView(d.c_str()) : view;
  return {{"inkpass/ocio:config", config_text_locked()},
          {"inkpass/ocio:display", d},
          {"inkpass/ocio:view", v}};
}

Metadata scene_linear_record() {
  std::lock_guard lock(g_mutex);
  const auto& config = config_locked();
  auto space = config->getColorSpace(OCIO::ROLE_SCENE_LINEAR);
  Metadata m{{"inkpass/ocio:config", config_text_locked()}};
  if (space) m["oiio:ColorSpace"] = std::string(space->getName());
  return m;
}

namespace {

using Matrix3 = std::array<std::array<double, 3>, 3>;

Matrix3 multiply(const Matrix3& a, const Matrix3& b) {
  Matrix3 m{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) m[i][j] += a[i][k] * b[k][j];
  return m;
}

double determinant(const Matrix3& m) {
  return m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
         m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
         m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
}

Matrix3 inverse(const Matrix3& m) {
  const double det = determinant(m);
  Matrix3 r{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      const int a = (j + 1) % 3, b = (j + 2) % 3, c = (i + 1) % 3, d = (i + 2) % 3;
      r[i][j] = (m[a][c] * m[b][d] - m[a][d] * m[b][c]) / det;
    }
  return r;
}

std::array<double, 3> xyz_of(double x, double y) {
  return {x / y, 1.0, (1.0 - x - y) / y};
}

// The XYZ of each primary (y = 1), one per column.
Matrix3 primaries_xyz(const std::array<float, 8>& xy) {
  Matrix3 p{};
  for (int c = 0; c < 3; ++c) {
    const auto v = xyz_of(xy[size_t(2 * c)], xy[size_t(2 * c + 1)]);
    for (int i = 0; i < 3; ++i) p[i][c] = v[size_t(i)];
  }
  return p;
}

// RGB -> XYZ of a set of primaries and white (SMPTE RP 177).
Matrix3 rgb_to_xyz(const std::array<float, 8>& xy) {
  Matrix3 p = primaries_xyz(xy);
  const auto w = xyz_of(xy[6], xy[7]);
  const Matrix3 pi = inverse(p);
  for (int c = 0; c < 3; ++c) {
    const double s = pi[c][0] * w[0] + pi[c][1] * w[1] + pi[c][2] * w[2];
    for (int i = 0; i < 3; ++i) p[i][c] *= s;
  }
  return p;
}

// Bradford chromatic adaptation from one white (x, y) to another.
Matrix3 bradford(double xs, double ys, double xd, double yd) {
  const Matrix3 b{
      {{0.8951, 0.2664, -0.1614}, {-0.7502, 1.7135, 0.0367}, {0.0389, -0.0685, 1.0296}}};
  const auto ws = xyz_of(xs, ys), wd = xyz_of(xd, yd);
  Matrix3 scale{};
  for (int i = 0; i < 3; ++i) {
    const double s = b[i][0] * ws[0] + b[i][1] * ws[1] + b[i][2] * ws[2];
    const double d = b[i][0] * wd[0] + b[i][1] * wd[1] + b[i][2] * wd[2];
    scale[i][i] = d / s;
  }
  return multiply(inverse(b), multiply(scale, b));
}

// ACES2065-1 (AP0, the ACES white): what the aces_interchange role names in every OCIO 2
// config (OCIO's own definition of the role).
constexpr std::array<float, 8> kAp0{0.7347f, 0.2653f,  0.0f,     1.0f,
                                    0.0001f, -0.0770f, 0.32168f, 0.33767f};

// Primaries a matrix can be made from: finite, no y of 0, not on one line, and a white
// inside no degenerate corner.
bool usable(const Chromaticities& c) {
  for (float v : c.xy)
    if (!std::isfinite(v) || std::fabs(v) > 10.0f) return false;
  for (int i = 1; i < 8; i += 2)
    if (std::fabs(c.xy[size_t(i)]) < 1e-6f) return false;
  const double det = determinant(primaries_xyz(c.xy));
  if (!std::isfinite(det) || std::fabs(det) < 1e-9) return false;
  const Matrix3 m = rgb_to_xyz(c.xy);
  for (const auto& row : m)
    for (double v : row)
      if (!std::isfinite(v)) return false;
  return true;
}

Matrix3 to_ap0(const std::array<float, 8>& xy) {
  return multiply(inverse(rgb_to_xyz(kAp0)),
                  multiply(bradford(xy[6], xy[7], kAp0[6], kAp0[7]), rgb_to_xyz(xy)));
}

// The encoding a file's oiio:ColorSpace names, when it names one inkpass can build.
struct Encoding {
  enum Kind { unknown, linear, srgb, power } kind = unknown;
  double exponent = 1.0;
};

Encoding encoding_of(const std::string& declared, bool is_float) {
  std::string d;
  for (char c : declared) d += char(std::tolower(static_cast<unsigned char>(c)));
  if (d.empty()) return {is_float ? Encoding::linear : Encoding::srgb};
  if (d == "linear" || d == "lin_srgb" || d == "lin_rec709" || d == "scene_linear")
    return {Encoding::linear};
  if (d == "srgb" || d == "srgb_tx" || d == "srgb_texture") return {Encoding::srgb};
  for (const char* prefix : {"gammacorrected", "gamma"})
    if (d.rfind(prefix, 0) == 0) {
      const double g = std::atof(d.c_str() + std::strlen(prefix));
      if (g > 0.1 && g < 10) return {Encoding::power, g};
    }
  return {};
}

}  // namespace

ColorTransform file_to_scene_linear(const std::string& chosen, const FileColour& file,
                                    std::string* used) {
  auto say = [&](const std::string& what) {
    if (used) *used = what;
  };
  bool declared_known = false, has_interchange = false;
  std::string rule, integer_role;
  {
    std::lock_guard lock(g_mutex);
    const auto& config = config_locked();
    if (!chosen.empty()) require_colorspace(config, chosen);
    declared_known = !file.declared.empty() && config->getColorSpace(file.declared.c_str());
    has_interchange = config->hasRole(OCIO::ROLE_INTERCHANGE_SCENE);
    if (!file.path.empty() && !config->filepathOnlyMatchesDefaultRule(file.path.c_str()))
      rule = config->getColorSpaceFromFilepath(file.path.c_str());
    for (const char* role : {OCIO::ROLE_MATTE_PAINT, OCIO::ROLE_COLOR_PICKING})
      if (integer_role.empty() && config->hasRole(role)) integer_role = role;
  }
  if (!chosen.empty()) {
    say("the colorspace '" + chosen + "'");
    return to_scene_linear(chosen);
  }
  if (declared_known) {
    say("the file's colour space '" + file.declared + "'");
    return to_scene_linear(file.declared);
  }
  const Encoding encoding = encoding_of(file.declared, file.is_float);
  if (encoding.kind != Encoding::unknown && has_interchange) {
    const Chromaticities primaries = file.primaries.value_or(Chromaticities{});
    if (!usable(primaries))
      throw Failure({Severity::error,
                     "exr-chromaticities",
                     "its chromaticities attribute " + metadata_value_text(primaries) +
                         " gives no colour space (a y of 0, a value that is not a number, or "
                         "primaries on one line)",
                     {file.path},
                     "give Read a colorspace, or fix the attribute"},
                    ExitCode::malformed_input);
    std::string key =
        "file:" + std::to_string(int(encoding.kind)) + ":" + std::to_string(encoding.exponent);
    for (float v : primaries.xy) key += ":" + std::to_string(v);
    say(file.primaries ? "the file's primaries" : "Rec.709 primaries");
    return make_color_transform(compile(key, [&](const OCIO::ConstConfigRcPtr& config) {
      auto group = OCIO::GroupTransform::Create();
      if (encoding.kind == Encoding::srgb) {
        auto decode = OCIO::ExponentWithLinearTransform::Create();
        decode->setGamma({2.4, 2.4, 2.4, 1.0});
        decode->setOffset({0.055, 0.055, 0.055, 0.0});
        group->appendTransform(decode);
      } else if (encoding.kind == Encoding::power) {
        auto decode = OCIO::ExponentTransform::Create();
        decode->setValue({encoding.exponent, encoding.exponent, encoding.exponent, 1.0});
        group->appendTransform(decode);
      }
      // The primaries into the config: file RGB -> ACES2065-1 -> scene_linear. Where the
      // whole is the identity (the config's scene_linear has these primaries), it is left
      // out, so such files are read exactly as they are.
      const Matrix3 m = to_ap0(primaries.xy);
      auto matrix = OCIO::MatrixTransform::Create();
      double m44[16] = {m[0][0], m[0][1], m[0][2], 0, m[1][0], m[1][1], m[1][2], 0,
                        m[2][0], m[2][1], m[2][2], 0, 0,       0,       0,       1};
      matrix->setMatrix(m44);
      auto into = OCIO::ColorSpaceTransform::Create();
      into->setSrc(OCIO::ROLE_INTERCHANGE_SCENE);
      into->setDst(OCIO::ROLE_SCENE_LINEAR);
      auto primaries_group = OCIO::GroupTransform::Create();
      primaries_group->appendTransform(matrix);
      primaries_group->appendTransform(into);
      const auto cpu = config->getProcessor(primaries_group)->getDefaultCPUProcessor();
      bool identity = true;
      for (int c = 0; c < 3; ++c) {
        float rgb[3] = {0, 0, 0};
        rgb[c] = 1;
        cpu->applyRGB(rgb);
        for (int i = 0; i < 3; ++i) identity = identity && std::fabs(rgb[i] - (i == c)) < 1e-4f;
      }
      if (!identity) group->appendTransform(primaries_group);
      return config->getProcessor(group);
    }));
  }
  if (!rule.empty()) {
    say("the config's file rule, '" + rule + "'");
    return to_scene_linear(rule);
  }
  const std::string role =
      file.is_float || integer_role.empty() ? OCIO::ROLE_SCENE_LINEAR : integer_role;
  say("the config's role '" + role + "'");
  return to_scene_linear(role);
}

}  // namespace inkpass::io
