// Blur: separable Gaussian, out = in * G(sigma_px) along x then y, kernel radius
// ceil(3 sigma), clamp-to-edge. The kernel is OpenCV's cv::GaussianBlur (SIMD, separable),
// run on each strip of the output region as a view into the input window, so OpenCV reads
// the real neighbours around it and replicates only at the window's (the frame's) edge.

#include <cmath>
#include <opencv2/imgproc.hpp>

#include "nodes/kernels.h"
#include "nodes/node_support.h"
#include "nodes/opencv_support.h"

namespace inkpass::nodes {

namespace kernels {

int gaussian_radius(double sigma_px) {
  return int(std::ceil(3.0 * sigma_px));
}

void gaussian_blur_reference(const Plane& in, Plane& out, double sigma_px) {
  const int radius = gaussian_radius(sigma_px);
  const int w = in.width(), h = in.height();
  if (radius == 0) {
    out = in;
    return;
  }
  std::vector<double> weights(size_t(2 * radius + 1));
  double total = 0;
  for (int i = -radius; i <= radius; ++i)
    total += weights[size_t(i + radius)] = std::exp(-0.5 * i * i / (sigma_px * sigma_px));
  for (auto& wgt : weights) wgt /= total;
  std::vector<double> horizontal(size_t(w) * size_t(h));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      double sum = 0;
      for (int i = -radius; i <= radius; ++i)
        sum += weights[size_t(i + radius)] * in.at(std::clamp(x + i, 0, w - 1), y);
      horizontal[size_t(y) * size_t(w) + size_t(x)] = sum;
    }
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      double sum = 0;
      for (int i = -radius; i <= radius; ++i)
        sum += weights[size_t(i + radius)] *
               horizontal[size_t(std::clamp(y + i, 0, h - 1)) * size_t(w) + size_t(x)];
      out.at(x, y) = float(sum);
    }
}

}  // namespace kernels

namespace {

class BlurNode : public graph::StencilNode {
 public:
  explicit BlurNode(double sigma_px) : sigma_px_(sigma_px) { use_opencv_single_threaded(); }

  InferResult infer(const InferArgs& args) override {
    InferResult result;
    result.outputs.push_back(*args.inputs[0]);
    return result;
  }

  int halo_px() const override { return kernels::gaussian_radius(sigma_px_); }

  void run_rows(const RunArgs& args, int y0, int y1) const override {
    const Image& in = *args.inputs[0];
    Image& out = *args.outputs[0];
    const int size = 2 * halo_px() + 1;
    for (size_t c = 0; c < in.channels().size(); ++c) {
      cv::Mat src = mat_of(in, c, out.data_window(), y0, y1);
      cv::Mat dst = mat_of(out, c, out.data_window(), y0, y1);
      if (size == 1) {
        src.copyTo(dst);
      } else {
        cv::GaussianBlur(src, dst, cv::Size(size, size), sigma_px_, sigma_px_,
                         cv::BORDER_REPLICATE);
      }
    }
  }

 private:
  double sigma_px_;
};

}  // namespace

const NodeSpec& blur_spec() {
  static const NodeSpec spec{
      "Blur",
      "filter",
      "Gaussian blur of every channel, standard deviation sigma_px, edges clamped.",
      NodeKind::stencil,
      {InputSpec{"image", "The image to blur.", false, 0, {}}},
      {OutputSpec{"image", "The blurred image."}},
      {ParamSpec{"sigma_px",
                 ParamType::number,
                 2.0,
                 "Standard deviation in pixels (0: no blur).",
                 0.0,
                 200.0,
                 {}}},
      [](const NodeSetup& setup) {
        return std::make_unique<BlurNode>(setup.params.number("sigma_px"));
      }};
  return spec;
}

}  // namespace inkpass::nodes
