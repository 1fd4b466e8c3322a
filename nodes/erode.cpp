// Erode: out(x) = min of in over the disk of radius_px around x (grey-level erosion);
// the kernel is OpenCV's cv::erode, measured against our scalar reference (nodes/morphology.cpp).

#include "nodes/morphology.h"

namespace inkpass::nodes {

const graph::NodeSpec& erode_spec() {
  static const graph::NodeSpec spec = morphology_spec(Morphology::erode);
  return spec;
}

}  // namespace inkpass::nodes
