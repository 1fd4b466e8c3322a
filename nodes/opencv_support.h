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

// Channel `c` of `image` over `region`'s columns and rows [y0, y1) (display coordinates, inside
// the image's data window): a view whose parent is the whole data window, so OpenCV's filters
// read real pixels beyond the view and apply their border only at the data window's edge.
inline cv::Mat mat_of(const Image& image, size_t c, const Region& region, int y0, int y1) {
  const Region& data = image.data_window();
  return mat_of(image.channels()[c].plane)(
      cv::Rect(region.x0 - data.x0, y0 - data.y0, region.width(), y1 - y0));
}

// Called by every node that uses OpenCV, before its first call.
void use_opencv_single_threaded();

}  // namespace inkpass::nodes
