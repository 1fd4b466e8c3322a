#pragma once
// The lighting model of the light AOV (method.md §1; the paper's §3 shader):
//   DFO     = min(k / r^2, 1)          (directional lights: 1)
//   Cbright = sum over lights of DFO * visibility * (Ldiff * lit.y + Lspec * lit.z) + Lamb
// with Cg's lit(n.l, n.h, m): lit.y = max(n.l, 0), lit.z = n.l > 0 ? max(n.h, 0)^m : 0.

#include <algorithm>
#include <cmath>

#include "core/vec.h"

namespace inkpass::render {

// Distance fall-off: full strength within sqrt(k) of the light, inverse-square beyond.
inline float distance_falloff(float k, float r_squared) {
  return r_squared > 0 ? std::min(k / r_squared, 1.0f) : 1.0f;
}

struct Lit {
  float diffuse = 0;   // lit.y
  float specular = 0;  // lit.z
};

// n: unit shading normal; l: unit direction to the light; v: unit direction to the eye.
inline Lit blinn_phong(Vec3 n, Vec3 l, Vec3 v, float shininess) {
  const float n_dot_l = dot(n, l);
  Lit lit;
  lit.diffuse = std::max(n_dot_l, 0.0f);
  if (n_dot_l > 0) {
    const Vec3 h = normalize(l + v);
    lit.specular = std::pow(std::max(dot(n, h), 0.0f), shininess);
  }
  return lit;
}

// glTF spot cone: 1 inside the inner cone, 0 outside the outer, smooth between.
inline float spot_factor(float cos_angle, float inner_half_angle, float outer_half_angle) {
  const float cos_outer = std::cos(outer_half_angle), cos_inner = std::cos(inner_half_angle);
  if (cos_inner - cos_outer <= 1e-6f) return cos_angle >= cos_outer ? 1.0f : 0.0f;
  const float t = std::clamp((cos_angle - cos_outer) / (cos_inner - cos_outer), 0.0f, 1.0f);
  return t * t * (3 - 2 * t);
}

}  // namespace inkpass::render
