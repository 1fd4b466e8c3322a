#pragma once
// Vertex normals recomputed from a mesh's faces, for files whose normals are one per face
// (faceted shading) or missing: `inkpass render --smooth-normals DEG`. Each corner of a
// triangle gets the area-weighted sum of the normals of the triangles that share its
// position and lie within `crease_degrees` of its own triangle:
//   n(corner of f) = normalize( sum over faces g at the corner's position with
//                               angle(n_f, n_g) <= crease of cross(g1 - g0, g2 - g0) )
// (the smoothing angle of 3ds Max and Blender's auto smooth), each face turned to the side
// the file's normals call outside. A vertex whose corners end up with different normals is
// split; vertices are never merged (their texture coordinates may differ). Pure: no Assimp
// types.

#include <cstdint>
#include <vector>

#include "core/vec.h"

namespace inkpass::render {

struct SmoothedNormals {
  std::vector<uint32_t> source_vertex;  // per vertex of the result: the vertex it copies
  std::vector<Vec3> normals;            // per vertex of the result, unit length
  std::vector<uint32_t> indices;        // the triangles, over the result's vertices
};

// `indices`: triangles, 3 per face, each < positions.size(). A degenerate triangle keeps
// `fallback_normals` (the file's) at its corners.
SmoothedNormals smooth_normals(const std::vector<Vec3>& positions,
                               const std::vector<Vec3>& fallback_normals,
                               const std::vector<uint32_t>& indices, float crease_degrees);

}  // namespace inkpass::render
