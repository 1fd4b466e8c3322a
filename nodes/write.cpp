// Write: the graph's output, one file per frame. EXR keeps scene-linear values with a
// chosen pixel type and compression; PNG/JPEG/TIFF go through the OCIO display transform
// (design.md, colour), or unconverted with `data`. Every write is atomic (io/atomic_file.h).

#include <filesystem>

#include "core/text.h"
#include "io/atomic_file.h"
#include "io/color.h"
#include "io/frames.h"
#include "io/image_io.h"
#include "nodes/node_support.h"

namespace inkpass::nodes {

namespace {

class WriteNode : public graph::SinkNode {
 public:
  explicit WriteNode(const NodeSetup& setup) : setup_(setup), path_(setup.resolve_path("path")) {
    const Params& p = setup.params;
    options_.compression = io::parse_compression(p.string("compression"));
    options_.default_type =
        p.string("type") == "float" ? io::PixelType::float32 : io::PixelType::half;
    options_.data = p.boolean("data");
    options_.display = p.string("display");
    options_.view = p.string("view");
    options_.bits = int(p.integer("bits"));
    options_.png_compression = int(p.integer("png_compression"));
    options_.jpeg_quality = int(p.integer("jpeg_quality"));
    is_exr_ = to_lower(std::filesystem::path(path_).extension().string()) == ".exr";
  }

  InferResult infer(const InferArgs& args) override {
    InferResult result;
    if (setup_.frames.size() > 1 && !io::has_frame_token(setup_.params.string("path")))
      result.problems.push_back(
          NodeProblem{"path-frame-token",
                      "the run has " + std::to_string(setup_.frames.size()) +
                          " frames but 'path' has no frame token, so each frame would "
                          "overwrite the last",
                      "path",
                      {},
                      "put #### in the file name"});
    if (options_.bits != 8 && options_.bits != 16)
      result.problems.push_back(
          NodeProblem{"param-range",
                      "'bits' must be 8 or 16, got " + std::to_string(options_.bits),
                      "bits",
                      {},
                      {}});
    for (const auto& c : args.inputs[0]->channels)
      if (c != "R" && c != "G" && c != "B") options_.data_channels.push_back(c);
    if (options_.data_channels.size() == args.inputs[0]->channels.size())
      options_.data_channels.clear();
    return result;
  }

  std::vector<std::string> files_written() const override { return {path_}; }

  void run(const RunArgs& args) const override {
    io::make_parent_folders(path_);
    size_t non_finite = 0;
    io::WriteOptions options = options_;
    options.non_finite_pixels = &non_finite;
    // A scene-linear EXR says which config's scene_linear its colour is (a PNG records its
    // display and view as it is encoded, io/oiio_io.cpp).
    if (is_exr_ && !options.data && args.inputs[0]->has_channel("R"))
      options.metadata.merge(io::scene_linear_record());
    io::write_image(*args.inputs[0], path_, options);
    if (non_finite > 0 && args.warnings)
      args.warnings->push_back(NodeProblem{
          "non-finite-pixels",
          std::to_string(non_finite) + " pixel" + (non_finite == 1 ? "" : "s") +
              " held NaN or infinite values, which '" + path_ +
              "' cannot store: NaN written as 0, infinities clamped",
          "path",
          {},
          "a float EXR keeps them: write the nodes above this one to EXR to find where they "
          "start (a division by a zero alpha, a log of 0)"});
  }

 private:
  NodeSetup setup_;
  std::string path_;
  bool is_exr_ = false;  // a scene-linear EXR records its config's scene_linear
  io::WriteOptions options_;
};

}  // namespace

const NodeSpec& write_spec() {
  static const NodeSpec spec{
      "Write",
      "input/output",
      "Writes its input to a file per frame, by extension: .exr (linear), .png/.jpg/.tif "
      "(through the OCIO display transform unless data is set). Missing folders are created; "
      "the file appears only when complete (atomic rename).",
      NodeKind::sink,
      {InputSpec{"image", "The image to write.", false, 0, {}}},
      {},
      {ParamSpec{"path",
                 ParamType::path,
                 nullptr,
                 "The file; relative to the graph file, with a frame token (####) for sequences.",
                 0,
                 0,
                 {}},
       ParamSpec{"compression",
                 ParamType::choice,
                 "zip",
                 "EXR compression.",
                 0,
                 0,
                 {"zip", "zips", "piz", "rle", "none", "dwaa"}},
       ParamSpec{"type", ParamType::choice, "half", "EXR pixel type.", 0, 0, {"half", "float"}},
       ParamSpec{"data",
                 ParamType::boolean,
                 false,
                 "PNG/JPEG/TIFF: write values as they are (masks, data), no display transform.",
                 0,
                 0,
                 {}},
       ParamSpec{"display",
                 ParamType::string,
                 "",
                 "OCIO display (empty: the config's default).",
                 0,
                 0,
                 {}},
       ParamSpec{
           "view", ParamType::string, "", "OCIO view (empty: the display's default).", 0, 0, {}},
       ParamSpec{"bits", ParamType::integer, 8, "PNG/TIFF bits per channel: 8 or 16.", 8, 16, {}},
       ParamSpec{"png_compression",
                 ParamType::integer,
                 3,
                 "PNG zlib level: 0 stored (fastest) .. 9 smallest. 3 takes half the time of "
                 "libpng's default 6 for files about 8% larger.",
                 0,
                 9,
                 {}},
       ParamSpec{"jpeg_quality", ParamType::integer, 95, "JPEG quality.", 1, 100, {}}},
      [](const NodeSetup& setup) { return std::make_unique<WriteNode>(setup); }};
  return spec;
}

}  // namespace inkpass::nodes
