#pragma once
// Analytic meshes for renderer tests and benchmarks.

#include <cmath>
#include <string>

#include "render/scene.h"

namespace inkpass::test {

// A UV sphere: lat-long UVs, exact unit normals, `segments` around and `rings` pole to pole.
inline render::Mesh uv_sphere(const std::string& name, Vec3 centre, float radius, int segments,
                              int rings) {
  constexpr float kPi = 3.14159265358979f;
  render::Mesh m;
  m.name = name;
  for (int r = 0; r <= rings; ++r) {
    const float theta = kPi * float(r) / float(rings);
    for (int s = 0; s <= segments; ++s) {
      const float phi = 2 * kPi * float(s) / float(segments);
      const Vec3 n{std::sin(theta) * std::cos(phi), std::cos(theta),
                   std::sin(theta) * std::sin(phi)};
      m.positions.push_back(centre + n * radius);
      m.normals.push_back(n);
      m.uvs.push_back({float(s) / float(segments), float(r) / float(rings)});
    }
  }
  for (int r = 0; r < rings; ++r)
    for (int s = 0; s < segments; ++s) {
      const uint32_t a = uint32_t(r * (segments + 1) + s), b = a + uint32_t(segments + 1);
      m.indices.insert(m.indices.end(), {a, b, a + 1, a + 1, b, b + 1});
    }
  return m;
}

}  // namespace inkpass::test
