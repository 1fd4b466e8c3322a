// inkpass render: a scene file (through Assimp) to one multichannel AOV EXR per frame,
// ray cast with Embree (design.md, AOV channels; method.md §1 lighting, §4 inverted hull).

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <type_traits>

#include "app/commands.h"
#include "app/progress.h"
#include "core/diagnostics.h"
#include "io/atomic_file.h"
#include "io/frames.h"
#include "io/image_io.h"
#include "render/camera.h"
#include "render/embree_scene.h"
#include "render/renderer.h"
#include "render/scene_loader.h"

namespace inkpass::app {
namespace {

struct Options {
  std::string scene;
  std::string output;
  std::string frames = "1";
  double fps = 24;
  std::string size = "640x480";
  int spp = 1;
  uint32_t seed = 0;
  std::vector<std::string> aovs;
  std::vector<float> camera_position, camera_lookat, camera_up;
  float fov = 0;
  float turntable = 0;
  std::string turntable_frames;  // the shot the orbit spans; empty: --frames' first to last
  std::vector<float> ambient;
  float shininess = -1, diffuse = -1, specular = -1, falloff_scale = -1;
  bool no_shadows = false;
  bool no_terminator_offset = false;
  float hull_width = -1;
  float hull_width_px = 2.5f;
  std::vector<std::string> no_hull;
  std::string overrides;
  std::string isa;
  std::string compression = "zip";
  std::string layout;  // empty: multipart for zip and zips, else single
  bool stats = false;
  bool skip_existing = false;
  bool any_scene_format = false;
  double import_timeout = render::LoadOptions{}.import_timeout_seconds;
  float smooth_normals = -1;  // degrees; < 0: the file's normals
};

constexpr int kMaxSide = 16384;
// Bounds of the numeric options: finite, and far past any scene's needs.
constexpr double kMaxParameter = 1e30;
constexpr double kMaxTurntableDegrees = 1e6;

std::pair<int, int> parse_size(const std::string& text) {
  int w = 0, h = 0;
  char x = 0, extra = 0;
  std::istringstream in(text);
  if (!(in >> w >> x >> h) || (x != 'x' && x != 'X') || (in >> extra)) {
    fail_usage("size", "bad --size '" + text + "'", "write it as WIDTHxHEIGHT, e.g. 1920x1080");
  }
  if (w < 1 || h < 1 || w > kMaxSide || h > kMaxSide) {
    fail_usage("size", "--size " + text + " is out of range",
               "each side must be 1 to " + std::to_string(kMaxSide) + " pixels");
  }
  return {w, h};
}

Vec3 to_vec3(const std::vector<float>& v) {
  return {v[0], v[1], v[2]};
}

// The scene-override file: method.md §1 lighting parameters and per-object hull settings.
//   { "lighting": { "ambient": [r,g,b], "shininess": m, "diffuse": s, "specular": s,
//                   "falloff_scale": k, "shadows": true, "terminator_offset": true },
//     "hull_width": w,
//     "objects": { "Cube": { "hull": false }, "Sphere": { "hull_width": 0.02 } } }
struct Overrides {
  nlohmann::json json;
  std::string path;
};

Overrides read_overrides(const std::string& path) {
  std::ifstream in(path);
  if (!in) fail_usage("overrides", "cannot read the scene-override file '" + path + "'");
  std::stringstream text;
  text << in.rdbuf();
  const std::string s = text.str();
  try {
    return {nlohmann::json::parse(s, nullptr, true, /*ignore_comments=*/true), path};
  } catch (const nlohmann::json::parse_error& e) {
    int line = 1, col = 1;
    for (size_t i = 0; i + 1 < e.byte && i < s.size(); ++i) {
      if (s[i] == '\n') {
        ++line;
        col = 1;
      } else {
        ++col;
      }
    }
    throw Failure({Severity::error,
                   "overrides-syntax",
                   "not valid JSON: " + std::string(e.what()),
                   {path, line, col},
                   {}},
                  ExitCode::usage);
  }
}

template <typename T>
T json_get(const Overrides& o, const nlohmann::json& j, const char* key, const std::string& where) {
  T value;
  try {
    value = j.at(key).get<T>();
  } catch (const nlohmann::json::exception& e) {
    throw Failure(
        {Severity::error, "overrides-type", where + "." + key + ": " + e.what(), {o.path}, {}},
        ExitCode::usage);
  }
  // JSON numbers too large for a float (1e39) arrive as infinity: a typing error.
  auto check = [&](float v) {
    if (!(v >= 0 && v <= float(kMaxParameter)))
      throw Failure({Severity::error,
                     "overrides-range",
                     where + "." + key + " must be a number from 0 to 1e30",
                     {o.path},
                     {}},
                    ExitCode::usage);
  };
  if constexpr (std::is_same_v<T, float>) check(value);
  if constexpr (std::is_same_v<T, std::vector<float>>)
    for (float v : value) check(v);
  return value;
}

void apply_lighting(const Overrides& o, render::LightingSettings& l) {
  if (!o.json.contains("lighting")) return;
  const auto& j = o.json["lighting"];
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string& k = it.key();
    if (k == "ambient") {
      const auto v = json_get<std::vector<float>>(o, j, "ambient", "lighting");
      if (v.size() != 3)
        fail_usage("overrides-type", o.path + ": lighting.ambient needs 3 numbers");
      l.ambient = {v[0], v[1], v[2]};
    } else if (k == "shininess") {
      l.shininess = json_get<float>(o, j, "shininess", "lighting");
    } else if (k == "diffuse") {
      l.diffuse = json_get<float>(o, j, "diffuse", "lighting");
    } else if (k == "specular") {
      l.specular = json_get<float>(o, j, "specular", "lighting");
    } else if (k == "falloff_scale") {
      l.falloff_scale = json_get<float>(o, j, "falloff_scale", "lighting");
    } else if (k == "shadows") {
      l.shadows = json_get<bool>(o, j, "shadows", "lighting");
    } else if (k == "terminator_offset") {
      l.terminator_offset = json_get<bool>(o, j, "terminator_offset", "lighting");
    } else {
      throw Failure(
          {Severity::error,
           "overrides-unknown",
           "unknown key lighting." + k,
           {o.path},
           "lighting takes ambient, shininess, diffuse, specular, falloff_scale, shadows, "
           "terminator_offset"},
          ExitCode::usage);
    }
  }
}

void apply_objects(const Overrides& o, render::Scene& scene) {
  if (!o.json.contains("objects")) return;
  for (auto it = o.json["objects"].begin(); it != o.json["objects"].end(); ++it) {
    bool found = false;
    for (auto& mesh : scene.meshes) {
      if (mesh.name != it.key()) continue;
      found = true;
      if (it->contains("hull"))
        mesh.in_hull = json_get<bool>(o, *it, "hull", "objects." + it.key());
      if (it->contains("hull_width"))
        mesh.hull_width = json_get<float>(o, *it, "hull_width", "objects." + it.key());
    }
    if (!found) {
      std::string names;
      for (const auto& m : scene.meshes) names += (names.empty() ? "" : ", ") + m.name;
      throw Failure({Severity::error,
                     "overrides-object",
                     "the scene has no object '" + it.key() + "'",
                     {o.path},
                     "its objects are " + names},
                    ExitCode::usage);
    }
  }
}

Metadata frame_metadata(const render::Camera& camera, float aspect, const Options& o,
                        const render::RenderSettings& settings) {
  auto to_exr = [](const Mat4& m) {  // OpenEXR's M44f multiplies row vectors: transpose
    Matrix44 out;
    const Mat4 t = m.transposed();
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) out[size_t(r * 4 + c)] = t.m[r][c];
    return out;
  };
  Metadata md;
  // The standard attributes as OpenEXR (and RenderMan, Nuke's camera recipes) define them:
  // left-handed +Z forward, NDC (0,0) top-left to (1,1) bottom-right.
  md["worldToCamera"] = to_exr(render::world_to_camera_exr(camera));
  md["worldToNDC"] = to_exr(render::world_to_ndc_exr(camera, aspect));
  // glTF's own convention (right-handed, -Z forward; NDC [-1,1], +Y up), for GL tools.
  md["inkpass/worldToCameraGL"] = to_exr(render::world_to_camera(camera));
  md["inkpass/worldToClipGL"] = to_exr(render::world_to_ndc(camera, aspect));
  md["chromaticities"] = Chromaticities{};  // Rec.709 primaries, D65
  md["software"] = std::string("inkpass render");
  md["inkpass/scene"] = o.scene;
  md["inkpass/camera"] = camera.name;
  md["inkpass/spp"] = settings.samples_per_pixel;
  md["inkpass/seed"] = int(settings.seed);
  md["inkpass/frame"] = settings.frame;
  md["inkpass/cameraSpace"] = std::string(
      "worldToCamera and worldToNDC as OpenEXR's standard attributes (left-handed, +Z "
      "forward; NDC (0,0) top-left, (1,1) bottom-right); inkpass/*GL as glTF (right-handed, "
      "-Z forward, +Y up); all row-vector (Imath)");
  md.merge(render::aov_descriptions(settings.aovs));
  return md;
}

int run_render(const Options& o) {
  const auto [width, height] = parse_size(o.size);
  const float aspect = float(width) / float(height);
  if (o.spp < 1 || o.spp > 4096) fail_usage("spp", "--spp must be 1 to 4096");
  if (!(o.fps > 0) || !std::isfinite(o.fps)) fail_usage("fps", "--fps must be a positive number");
  const std::vector<int> frames = io::parse_frame_spec(o.frames);
  if (frames.empty()) fail_usage("frame-spec", "--frames '" + o.frames + "' names no frames");
  // --turntable's orbit spans these frames: frame `orbit_first` is at 0 degrees, the frame
  // after `orbit_last` back at the start.
  const std::vector<int> orbit_frames =
      o.turntable_frames.empty() ? frames : io::parse_frame_spec(o.turntable_frames);
  if (orbit_frames.empty()) {
    fail_usage("frame-spec", "--turntable-frames '" + o.turntable_frames + "' names no frames");
  }
  const int orbit_first = *std::min_element(orbit_frames.begin(), orbit_frames.end());
  const int orbit_last = *std::max_element(orbit_frames.begin(), orbit_frames.end());
  if (frames.size() > 1 && !io::has_frame_token(o.output)) {
    fail_usage("output-pattern",
               "rendering " + std::to_string(frames.size()) + " frames to one file name '" +
                   o.output + "'",
               "put a frame token in -o, e.g. renders/shot.####.exr");
  }
  {
    std::string ext = std::filesystem::path(o.output).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return std::tolower(c); });
    if (ext != ".exr") {
      fail_usage("output", "-o '" + o.output + "' is not an .exr file",
                 "the renderer writes multichannel EXR; view a layer with 'inkpass convert'");
    }
  }

  render::RenderSettings settings;
  settings.width = width;
  settings.height = height;
  settings.samples_per_pixel = o.spp;
  settings.seed = o.seed;
  if (!o.aovs.empty()) {
    settings.aovs.clear();
    for (const auto& a : o.aovs) {
      if (a == "default") {  // the default set, to add to: --aovs default,pref
        const auto defaults = render::default_aovs();
        settings.aovs.insert(defaults.begin(), defaults.end());
        continue;
      }
      settings.aovs.insert(render::parse_aov(a));
    }
  }
  Overrides overrides;
  if (!o.overrides.empty()) overrides = read_overrides(o.overrides);
  if (!overrides.json.is_null()) apply_lighting(overrides, settings.lighting);
  // Command-line values win over the override file.
  auto& L = settings.lighting;
  if (o.ambient.size() == 1) L.ambient = {o.ambient[0], o.ambient[0], o.ambient[0]};
  if (o.ambient.size() == 3) L.ambient = to_vec3(o.ambient);
  if (o.ambient.size() != 0 && o.ambient.size() != 1 && o.ambient.size() != 3) {
    fail_usage(
        "ambient",
        "--ambient takes one value or three (r,g,b), not " + std::to_string(o.ambient.size()),
        "e.g. --ambient 0.1 or --ambient 0.1,0.1,0.12");
  }
  if (o.shininess >= 0) L.shininess = o.shininess;
  if (o.diffuse >= 0) L.diffuse = o.diffuse;
  if (o.specular >= 0) L.specular = o.specular;
  if (o.falloff_scale >= 0) L.falloff_scale = o.falloff_scale;
  if (o.no_shadows) L.shadows = false;
  if (o.no_terminator_offset) L.terminator_offset = false;

  render::CameraOverride camera_override;
  if (!o.camera_position.empty()) camera_override.position = to_vec3(o.camera_position);
  if (!o.camera_lookat.empty()) camera_override.look_at = to_vec3(o.camera_lookat);
  if (!o.camera_up.empty()) camera_override.up = to_vec3(o.camera_up);
  if (o.fov > 0) camera_override.vertical_fov_degrees = o.fov;

  render::LoadOptions load;
  load.all_formats = o.any_scene_format;
  load.import_timeout_seconds = o.import_timeout;
  load.smooth_normals_degrees = o.smooth_normals;
  const render::SceneFile file = render::SceneFile::load(o.scene, load);
  const bool animated = file.animation_duration() > 0;
  io::WriteOptions write;
  write.compression = io::parse_compression(o.compression);
  write.exr_multipart =
      o.layout == "multipart" || (o.layout.empty() && (write.compression == io::Compression::zip ||
                                                       write.compression == io::Compression::zips));
  if (write.exr_multipart && write.compression != io::Compression::zip &&
      write.compression != io::Compression::zips)
    fail_usage("exr-multipart-compression",
               "--layout multipart writes zip or zips, not " + o.compression,
               "use --compression zip (or zips) with --layout multipart");
  for (const auto& c : render::aov_channels(settings.aovs)) {
    write.channel_types[c.name] = c.is_float ? io::PixelType::float32 : io::PixelType::half;
    if (c.is_data) write.data_channels.push_back(c.name);
  }

  std::unique_ptr<render::Scene> scene;
  std::unique_ptr<render::RayScene> rays;
  int done = 0;
  Image image;  // reused from frame to frame
  for (const int frame : frames) {
    const std::string path = io::expand_frame_pattern(o.output, frame);
    if (o.skip_existing && std::filesystem::exists(path)) {
      // Writes are atomic: a file that exists is whole. A resumed (requeued) task clears
      // what its killed run left and renders only the rest.
      io::remove_stale_temporaries(std::filesystem::path(path).parent_path());
      ++done;
      std::cerr << "inkpass: info[skip-existing]: frame " << frame << ": '" << path
                << "' exists, skipped\n";
      print_progress(std::cout, done, int(frames.size()));
      continue;
    }
    const double seconds = double(frame - 1) / o.fps;  // frame 1 is the animation's start
    if (!scene || animated) {
      rays.reset();
      scene = std::make_unique<render::Scene>(file.evaluate(seconds));
      if (done == 0)  // every evaluation of the file repeats the same warnings
        for (const auto& w : scene->warnings) std::cerr << "inkpass: " << w.format() << "\n";
      for (auto& mesh : scene->meshes)
        if (std::find(o.no_hull.begin(), o.no_hull.end(), mesh.name) != o.no_hull.end())
          mesh.in_hull = false;
      if (!overrides.json.is_null()) apply_objects(overrides, *scene);
      float hull_width = -1;  // world units for every mesh; < 0: from --hull-width-px
      if (!overrides.json.is_null() && overrides.json.contains("hull_width"))
        hull_width = json_get<float>(overrides, overrides.json, "hull_width", "");
      if (o.hull_width >= 0) hull_width = o.hull_width;
      // Widths in pixels become world offsets at each object's distance from the camera, so
      // near and far objects get lines of about the same width.
      const render::Camera first = render::choose_camera(*scene, aspect, camera_override);
      for (auto& mesh : scene->meshes) {
        if (mesh.hull_width >= 0) continue;
        if (hull_width >= 0) {
          mesh.hull_width = hull_width;
          continue;
        }
        Vec3 lo = mesh.positions.front(), hi = lo;
        for (const Vec3& p : mesh.positions) {
          lo = min(lo, p);
          hi = max(hi, p);
        }
        mesh.hull_width =
            o.hull_width_px * render::pixel_footprint(first, height, (lo + hi) * 0.5f);
      }
      rays = std::make_unique<render::RayScene>(*scene, render::DeviceOptions{o.isa});
    }
    render::Camera camera = render::choose_camera(*scene, aspect, camera_override);
    if (o.turntable != 0) {
      // From the frame's number, not its place in --frames: a farm chunk (--frames 9-12
      // --turntable-frames 1-48) renders the frames a whole-shot render does.
      const double turn = double(frame - orbit_first) / double(orbit_last - orbit_first + 1);
      camera = render::orbit_camera(camera, *scene, float(o.turntable * turn));
    }
    settings.frame = frame;
    io::make_parent_folders(path);  // as the Write node does: before the frame's work
    render::RenderStats stats;
    const auto start = std::chrono::steady_clock::now();
    render::render_frame(*rays, camera, settings, image, &stats);
    const double seconds_taken =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    image.metadata().merge(frame_metadata(camera, aspect, o, settings));
    io::write_image(image, path, write);
    ++done;
    std::cout << "Saved: '" << path << "'\n";
    print_progress(std::cout, done, int(frames.size()));
    if (o.stats) {
      const double rays_total = double(stats.primary_rays + stats.shadow_rays + stats.hull_rays);
      std::cerr << "inkpass: info[render-stats]: frame " << frame << ": " << seconds_taken * 1000
                << " ms, " << stats.primary_rays << " primary + " << stats.shadow_rays
                << " shadow + " << stats.hull_rays << " hull rays, "
                << rays_total / seconds_taken / 1e6 << " Mrays/s\n";
    }
  }
  return int(ExitCode::ok);
}

}  // namespace

Subcommand add_render_command(CLI::App& root) {
  auto o = std::make_shared<Options>();
  CLI::App* cli = root.add_subcommand("render", "Render a scene file to AOV EXRs (one per frame)");
  cli->add_option("scene", o->scene, "Scene file: glTF (.gltf/.glb), OBJ, PLY, FBX, ...")
      ->required();
  cli->add_option("-o,--output", o->output,
                  "Output EXR, with a frame token for sequences (shot.####.exr)")
      ->required();
  cli->add_option("--frames", o->frames, "Frames: 1-24, 1-100x2, 1,5,9 (frame 1 = animation start)")
      ->capture_default_str();
  cli->add_option("--fps", o->fps, "Frames per second for sampling animation")
      ->capture_default_str();
  cli->add_option("--size", o->size, "Image size WIDTHxHEIGHT")->capture_default_str();
  cli->add_option("--spp", o->spp, "Stratified samples per pixel")->capture_default_str();
  cli->add_option("--seed", o->seed, "Seed of the per-pixel sample generator")
      ->capture_default_str();
  cli->add_option("--aovs", o->aovs,
                  "AOVs to write (default all but light_components and pref): beauty, albedo, "
                  "light, light_components, depth, normal, position, pref, uv, uvd, id, hull; "
                  "default: the default set (default,pref adds Pref)")
      ->delimiter(',');
  const CLI::Validator coordinate =
      number_in(-render::kMaxSceneCoordinate, render::kMaxSceneCoordinate, "COORDINATE");
  const CLI::Validator non_negative = number_in(0, kMaxParameter, "NONNEGATIVE");
  cli->add_option("--camera-position", o->camera_position, "Camera position x,y,z")
      ->delimiter(',')
      ->expected(3)
      ->check(coordinate);
  cli->add_option("--camera-lookat", o->camera_lookat, "Point the camera looks at x,y,z")
      ->delimiter(',')
      ->expected(3)
      ->check(coordinate);
  cli->add_option("--camera-up", o->camera_up, "Camera up vector x,y,z (default 0,1,0)")
      ->delimiter(',')
      ->expected(3)
      ->check(coordinate);
  cli->add_option("--fov", o->fov, "Vertical field of view in degrees")
      ->check(CLI::Range(1.0f, 179.0f));
  auto* turntable =
      cli->add_option("--turntable", o->turntable,
                      "Orbit the camera this many degrees about the scene's vertical axis over the "
                      "frames (by frame number); positive turns anticlockwise seen from above")
          ->check(number_in(-kMaxTurntableDegrees, kMaxTurntableDegrees, "DEGREES"));
  cli->add_option("--turntable-frames", o->turntable_frames,
                  "The shot's frames the orbit spans, when --frames renders part of it (a farm "
                  "chunk): default --frames' first to last")
      ->needs(turntable);
  cli->add_option("--ambient", o->ambient, "Ambient light Lamb: one value or r,g,b")
      ->delimiter(',')
      ->check(non_negative);
  cli->add_option("--shininess", o->shininess, "Blinn-Phong exponent m")->check(non_negative);
  cli->add_option("--diffuse", o->diffuse, "Diffuse scale of every light")->check(non_negative);
  cli->add_option("--specular", o->specular, "Specular scale of every light")->check(non_negative);
  cli->add_option("--falloff-scale", o->falloff_scale,
                  "k of the fall-off min(k/r^2, 1) for all point/spot lights (default: each "
                  "light's intensity)")
      ->check(non_negative);
  cli->add_flag("--no-shadows", o->no_shadows, "Do not trace shadow rays");
  cli->add_flag("--no-terminator-offset", o->no_terminator_offset,
                "Start shadow rays from the flat triangle, not from the vertices' tangent planes "
                "(Hanika 2021): the stair-stepped terminator of low-poly smooth meshes, for "
                "comparison");
  cli->add_option("--hull-width", o->hull_width,
                  "Inverted-hull offset in scene units, for every object")
      ->check(non_negative);
  cli->add_option("--hull-width-px", o->hull_width_px,
                  "Inverted-hull offset in pixels at each object's distance (when no --hull-width)")
      ->check(non_negative)
      ->capture_default_str();
  cli->add_option("--no-hull", o->no_hull, "Objects left out of the inverted-hull outline")
      ->delimiter(',');
  cli->add_option("--overrides", o->overrides,
                  "Scene-override JSON file (lighting, per-object hull)")
      ->check(CLI::ExistingFile);
  cli->add_option("--embree-isa", o->isa,
                  "Fix Embree's ISA (for goldens): sse2, sse4.2, avx, avx2 or avx512; env "
                  "INKPASS_EMBREE_ISA")
      ->check(CLI::IsMember(render::kEmbreeIsas));
  cli->add_option("--compression", o->compression, "EXR compression: zip, zips, piz, none, rle")
      ->capture_default_str();
  cli->add_option("--layout", o->layout,
                  "EXR layout: multipart (one part per AOV layer, as Nuke and Arnold write: a "
                  "compositor decodes only the layers it reads; zip or zips) or single (one "
                  "part, every AOV) (default: multipart for zip and zips, else single)")
      ->check(CLI::IsMember({"single", "multipart"}));
  cli->add_flag("--stats", o->stats, "Print time and rays per second for each frame");
  cli->add_flag("--skip-existing", o->skip_existing,
                "Skip frames whose output exists (writes are atomic, so it is complete): a "
                "re-run or requeued farm task renders only what is missing");
  cli->add_flag("--any-scene-format", o->any_scene_format,
                "Open every format Assimp reads (Collada, 3DS, ...), not only glTF/OBJ/PLY/FBX: "
                "for files you trust, some of those readers are not robust to bad input");
  cli->add_option("--import-timeout", o->import_timeout,
                  "Seconds the scene import may take before it is stopped as hung "
                  "(scene-import-timeout); 0: no limit")
      ->check(CLI::Range(0.0, 1e9))
      ->capture_default_str();
  cli->add_option("--smooth-normals", o->smooth_normals,
                  "Recompute every mesh's normals from its faces, smooth across edges whose faces "
                  "meet within DEG degrees and sharp beyond (for files with one normal per face, "
                  "or none); 0 makes every face flat")
      ->type_name("DEG")
      ->check(CLI::Range(0.0, 180.0));
  return {cli, [o] { return run_render(*o); }};
}

}  // namespace inkpass::app
