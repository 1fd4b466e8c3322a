#include "nodes/all_nodes.h"

#include <mutex>
#include <opencv2/core.hpp>

#include "nodes/opencv_support.h"

namespace inkpass::nodes {

const graph::Registry& registry() {
  static const graph::Registry all = [] {
    graph::Registry r;
    for (const auto* spec :
         {&read_spec(), &write_spec(), &constant_spec(), &shuffle_spec(), &multiply_spec(),
          &add_spec(), &screen_spec(), &over_spec(), &mix_spec(), &grade_spec(), &colorspace_spec(),
          &blur_spec(), &dilate_spec(), &erode_spec(), &cel_shade_spec(), &outline_spec(),
          &hatch_spec()})
      r.add(*spec);
    return r;
  }();
  return all;
}

void use_opencv_single_threaded() {
  static std::once_flag once;
  std::call_once(once, [] { cv::setNumThreads(0); });
}

}  // namespace inkpass::nodes
