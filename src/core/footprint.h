#pragma once
// Area-averaging footprints along one axis, for making an image smaller by any factor (the
// viewer's display filter, the engine's proxies): output pixel i averages the source pixels
// under [origin + i * step, origin + (i + 1) * step), clipped at `end`, each weighted by the
// part of it inside. For a whole-number step from a whole origin that is a box of `step`
// pixels with every weight 1.

#include <vector>

namespace inkpass {

struct Footprint {
  int first = 0, last = 0;  // source pixels, inclusive
  float first_weight = 1, last_weight = 1;
  float length = 1;  // the sum of the weights
  float weight(int i) const { return i == first ? first_weight : i == last ? last_weight : 1.0f; }
};

std::vector<Footprint> footprints(double origin, double end, double step, int count);

}  // namespace inkpass
