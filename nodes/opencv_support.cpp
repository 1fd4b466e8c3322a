#include "nodes/opencv_support.h"

#include <mutex>
#include <opencv2/core.hpp>

namespace inkpass::nodes {

void use_opencv_single_threaded() {
  static std::once_flag once;
  std::call_once(once, [] { cv::setNumThreads(0); });
}

}  // namespace inkpass::nodes
