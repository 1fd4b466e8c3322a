#include "render/smooth_normals.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "support/meshes.h"

namespace inkpass::render {
namespace {

// The mesh with one normal per face, as a faceted OBJ or STL holds it: every triangle its
// own three vertices, all with the face's normal.
Mesh faceted(const Mesh& smooth) {
  Mesh out;
  for (size_t f = 0; f + 2 < smooth.indices.size(); f += 3) {
    const Vec3 a = smooth.positions[smooth.indices[f]], b = smooth.positions[smooth.indices[f + 1]],
               c = smooth.positions[smooth.indices[f + 2]];
    Vec3 n = normalize(cross(b - a, c - a));
    if (length(n) == 0) continue;                               // the poles' degenerate triangles
    if (dot(n, smooth.normals[smooth.indices[f]]) < 0) n = -n;  // outward, as the file says
    for (const Vec3& p : {a, b, c}) {
      out.indices.push_back(uint32_t(out.positions.size()));
      out.positions.push_back(p);
      out.normals.push_back(n);
    }
  }
  return out;
}

// A unit cube, each face two triangles over its own four vertices, normals outward.
Mesh cube() {
  Mesh m;
  for (int axis = 0; axis < 3; ++axis)
    for (float side : {-1.0f, 1.0f}) {
      Vec3 n{}, u{}, v{};
      (axis == 0 ? n.x : axis == 1 ? n.y : n.z) = side;
      (axis == 0 ? u.y : axis == 1 ? u.z : u.x) = 1;
      v = cross(n, u);
      const uint32_t base = uint32_t(m.positions.size());
      for (float s : {-1.0f, 1.0f})
        for (float t : {-1.0f, 1.0f}) {
          m.positions.push_back((n + u * s + v * t) * 0.5f);
          m.normals.push_back(n);
        }
      m.indices.insert(m.indices.end(), {base, base + 1, base + 3, base, base + 3, base + 2});
    }
  return m;
}

TEST(SmoothNormals, AFacetedSphereGetsItsRoundNormalsBack) {
  const Mesh mesh = faceted(test::uv_sphere("ball", {0, 0, 0}, 1, 24, 12));
  const SmoothedNormals s = smooth_normals(mesh.positions, mesh.normals, mesh.indices, 60);
  // The faceted normals are over 8 degrees off the sphere's somewhere (a dot under 0.99);
  // the smoothed ones within 3.6 (0.998: the skewed triangles by the poles).
  float worst_faceted = 1, worst_smoothed = 1;
  for (size_t v = 0; v < s.source_vertex.size(); ++v) {
    const Vec3 radial = normalize(mesh.positions[s.source_vertex[v]]);
    worst_faceted = std::min(worst_faceted, dot(mesh.normals[s.source_vertex[v]], radial));
    worst_smoothed = std::min(worst_smoothed, dot(s.normals[v], radial));
    EXPECT_NEAR(length(s.normals[v]), 1.0f, 1e-5f);
  }
  EXPECT_LT(worst_faceted, 0.99f);
  EXPECT_GT(worst_smoothed, 0.998f);
  ASSERT_EQ(s.indices.size(), mesh.indices.size());
  // Each corner still sits where it was.
  for (size_t c = 0; c < s.indices.size(); ++c) {
    const Vec3 was = mesh.positions[mesh.indices[c]],
               is = mesh.positions[s.source_vertex[s.indices[c]]];
    EXPECT_TRUE(was.x == is.x && was.y == is.y && was.z == is.z) << c;
  }
}

// The crease angle: a cube's faces meet at 90 degrees, so 60 keeps every face flat and 100
// rounds every corner into one normal pointing out of it.
TEST(SmoothNormals, EdgesSharperThanTheCreaseAngleStaySharp) {
  const Mesh box = cube();
  const SmoothedNormals sharp = smooth_normals(box.positions, box.normals, box.indices, 60);
  ASSERT_EQ(sharp.source_vertex.size(), 24u);
  for (size_t v = 0; v < 24; ++v) {
    const Vec3 expected = box.normals[sharp.source_vertex[v]];
    EXPECT_GT(dot(sharp.normals[v], expected), 0.99999f) << v;
  }
  const SmoothedNormals round = smooth_normals(box.positions, box.normals, box.indices, 100);
  EXPECT_EQ(round.source_vertex.size(), 24u);  // vertices are kept, never merged
  for (size_t v = 0; v < round.source_vertex.size(); ++v) {
    const Vec3 corner = box.positions[round.source_vertex[v]] * 2.0f;  // (+-1, +-1, +-1)
    const Vec3 n = round.normals[v];
    for (float component_times_sign : {n.x * corner.x, n.y * corner.y, n.z * corner.z})
      EXPECT_GT(component_times_sign, 0.3f) << v;
    // The three vertices at this corner have the same normal.
    for (size_t w = 0; w < round.source_vertex.size(); ++w) {
      const Vec3 p = box.positions[round.source_vertex[w]],
                 q = box.positions[round.source_vertex[v]];
      if (p.x == q.x && p.y == q.y && p.z == q.z) {
        EXPECT_GT(dot(round.normals[w], n), 0.99999f);
      }
    }
  }
  // 0 degrees: every face flat, whatever the file said.
  const Mesh ball = test::uv_sphere("ball", {0, 0, 0}, 1, 8, 4);
  const SmoothedNormals flat = smooth_normals(ball.positions, ball.normals, ball.indices, 0);
  for (size_t c = 0; c + 2 < flat.indices.size(); c += 3) {
    const Vec3 a = ball.positions[flat.source_vertex[flat.indices[c]]];
    Vec3 face = normalize(cross(ball.positions[flat.source_vertex[flat.indices[c + 1]]] - a,
                                ball.positions[flat.source_vertex[flat.indices[c + 2]]] - a));
    if (length(face) == 0) continue;
    if (dot(face, ball.normals[flat.source_vertex[flat.indices[c]]]) < 0) face = -face;
    EXPECT_GT(dot(flat.normals[flat.indices[c]], face), 0.99999f) << c;
  }
}

// A UV seam repeats positions with other texture coordinates: the normals are smoothed across
// it, and its vertices stay apart so each keeps its UV.
TEST(SmoothNormals, UvSeamsKeepTheirVerticesAndLoseTheirCrease) {
  const Mesh ball = test::uv_sphere("ball", {0, 0, 0}, 1, 16, 8);
  const SmoothedNormals s = smooth_normals(ball.positions, ball.normals, ball.indices, 60);
  // Seam vertices s = 0 and s = 16 of a ring: same position, both kept, same normal.
  const uint32_t ring = 3, first = ring * 17, last = ring * 17 + 16;
  int found_first = -1, found_last = -1;
  for (size_t v = 0; v < s.source_vertex.size(); ++v) {
    if (s.source_vertex[v] == first) found_first = int(v);
    if (s.source_vertex[v] == last) found_last = int(v);
  }
  ASSERT_GE(found_first, 0);
  ASSERT_GE(found_last, 0);
  EXPECT_GT(dot(s.normals[size_t(found_first)], s.normals[size_t(found_last)]), 0.99999f);
  EXPECT_GT(dot(s.normals[size_t(found_first)], ball.normals[first]), 0.99f);
}

}  // namespace
}  // namespace inkpass::render
