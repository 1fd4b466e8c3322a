// Shared by dilate.cpp and erode.cpp: out(x) = max (dilate) or min (erode) of in over the
// disk of radius r around x, pixels outside the image ignored (OpenCV's default border for
// morphology). Run as cv::dilate / cv::erode on each strip of the output region as a view
// into the input window, so the neighbours around a strip are real pixels and strips and
// regions give the whole-image result.

#include "nodes/morphology.h"

#include <opencv2/imgproc.hpp>

#include "nodes/kernels.h"
#include "nodes/node_support.h"
#include "nodes/opencv_support.h"

namespace inkpass::nodes {

namespace kernels {

// dx^2 + dy^2 <= r^2 + r, i.e. within r + 0.5 of the centre minus a hair: a disk that is the
// same under quarter turns (OpenCV's MORPH_ELLIPSE is not: at r = 2 it holds (2, 1) but not
// (1, 2)), and the 3x3 square at r = 1. Pixel counts 1, 9, 21, 37, 69 for r = 0..4.
cv::Mat disk_element(int radius_px) {
  const int size = 2 * radius_px + 1;
  cv::Mat element(size, size, CV_8U);
  for (int dy = -radius_px; dy <= radius_px; ++dy)
    for (int dx = -radius_px; dx <= radius_px; ++dx)
      element.at<unsigned char>(dy + radius_px, dx + radius_px) =
          dx * dx + dy * dy <= radius_px * radius_px + radius_px ? 1 : 0;
  return element;
}

void morphology_reference(const Plane& in, Plane& out, int radius_px, bool dilate) {
  cv::Mat element = disk_element(radius_px);
  for (int y = 0; y < in.height(); ++y) {
    for (int x = 0; x < in.width(); ++x) {
      float best = in.at(x, y);
      for (int dy = -radius_px; dy <= radius_px; ++dy) {
        for (int dx = -radius_px; dx <= radius_px; ++dx) {
          int sx = x + dx, sy = y + dy;
          if (sx < 0 || sy < 0 || sx >= in.width() || sy >= in.height()) continue;
          if (!element.at<unsigned char>(dy + radius_px, dx + radius_px)) continue;
          float v = in.at(sx, sy);
          best = dilate ? std::max(best, v) : std::min(best, v);
        }
      }
      out.at(x, y) = best;
    }
  }
}

}  // namespace kernels

namespace {

class MorphologyNode : public graph::StencilNode {
 public:
  MorphologyNode(Morphology op, int radius_px) : op_(op), radius_px_(radius_px) {
    use_opencv_single_threaded();
    element_ = kernels::disk_element(radius_px);
  }

  InferResult infer(const InferArgs& args) override {
    InferResult result;
    result.outputs.push_back(*args.inputs[0]);
    return result;
  }

  int halo_px() const override { return radius_px_; }

  void run_rows(const RunArgs& args, int y0, int y1) const override {
    const Image& in = *args.inputs[0];
    Image& out = *args.outputs[0];
    for (size_t c = 0; c < in.channels().size(); ++c) {
      cv::Mat src = mat_of(in, c, out.data_window(), y0, y1);
      cv::Mat dst = mat_of(out, c, out.data_window(), y0, y1);
      if (op_ == Morphology::dilate) {
        cv::dilate(src, dst, element_);
      } else {
        cv::erode(src, dst, element_);
      }
    }
  }

 private:
  Morphology op_;
  int radius_px_;
  cv::Mat element_;
};

}  // namespace

std::unique_ptr<graph::Node> make_morphology_node(Morphology op, int radius_px) {
  return std::make_unique<MorphologyNode>(op, radius_px);
}

graph::NodeSpec morphology_spec(Morphology op) {
  bool dilate = op == Morphology::dilate;
  return NodeSpec{
      dilate ? "Dilate" : "Erode",
      "filter",
      dilate
          ? "Grows bright areas: each pixel becomes the maximum over a disk of radius_px (thickens "
            "lines and masks)."
          : "Shrinks bright areas: each pixel becomes the minimum over a disk of radius_px (thins "
            "lines and masks).",
      NodeKind::stencil,
      {InputSpec{"image", "The image; every channel is filtered.", false, 0, {}}},
      {OutputSpec{"image", dilate ? "The dilated image." : "The eroded image."}},
      {ParamSpec{
          "radius_px", ParamType::integer, 1, "Disk radius in pixels (0: no change).", 0, 256, {}}},
      [op](const NodeSetup& setup) {
        return make_morphology_node(op, int(setup.params.integer("radius_px")));
      }};
}

}  // namespace inkpass::nodes
