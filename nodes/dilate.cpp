// Dilate: out(x) = max of in over the disk of radius_px around x (grey-level dilation);
// the kernel is OpenCV's cv::dilate, measured against our scalar reference (nodes/morphology.cpp).

#include "nodes/morphology.h"

namespace inkpass::nodes {

const graph::NodeSpec& dilate_spec() {
  static const graph::NodeSpec spec = morphology_spec(Morphology::dilate);
  return spec;
}

}  // namespace inkpass::nodes
