#include "io/color.h"

#include <OpenColorIO/OpenColorIO.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <functional>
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

}  // namespace inkpass::io
