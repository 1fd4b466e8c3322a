#pragma once
// OpenCV inside the engine's strips: planes viewed as cv::Mat without copying, and OpenCV's
// own threads off (TBB owns the threads: design.md, nodes).

#include <opencv2/core.hpp>

#include "core/image.h"

namespace inkpass::nodes {

inline cv::Mat mat_of(const Plane& plane) {
  return cv::Mat(plane.height(), plane.width(), CV_32F, const_cast<float*>(plane.data()),
                 size_t(plane.stride()) * sizeof(float));
}

// Called by every node that uses OpenCV, before its first call.
void use_opencv_single_threaded();

}  // namespace inkpass::nodes
