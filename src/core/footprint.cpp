#include "core/footprint.h"

#include <algorithm>
#include <cmath>

namespace inkpass {

std::vector<Footprint> footprints(double origin, double end, double step, int count) {
  std::vector<Footprint> out(static_cast<size_t>(std::max(0, count)));
  for (int i = 0; i < count; ++i) {
    const double a = origin + i * step;
    const double b = std::min(origin + (i + 1) * step, end);
    Footprint& f = out[size_t(i)];
    f.first = int(std::floor(a));
    f.last = std::max(f.first, int(std::ceil(b)) - 1);
    f.first_weight = float(std::min(b, f.first + 1.0) - a);
    f.last_weight = f.last > f.first ? float(b - f.last) : f.first_weight;
    f.length = float(b - a);
  }
  return out;
}

}  // namespace inkpass
