#include "render/smooth_normals.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>
#include <unordered_map>

namespace inkpass::render {
namespace {

// Corners whose positions lie within `epsilon` of each other share a position group: files
// repeat a corner's position for each face (bit for bit, or, across a UV seam computed by
// trigonometry, within rounding). A hash grid of epsilon cells; each group is found through
// the 27 cells around a point.
class PositionGroups {
 public:
  explicit PositionGroups(float epsilon) : epsilon_(epsilon) {}
  uint32_t group_of(Vec3 p) {
    const int64_t cx = cell(p.x), cy = cell(p.y), cz = cell(p.z);
    for (int64_t dz = -1; dz <= 1; ++dz)
      for (int64_t dy = -1; dy <= 1; ++dy)
        for (int64_t dx = -1; dx <= 1; ++dx) {
          const auto it = cells_.find(key(cx + dx, cy + dy, cz + dz));
          if (it == cells_.end()) continue;
          for (uint32_t g : it->second)
            if (length(representatives_[g] - p) <= epsilon_) return g;
        }
    const uint32_t g = uint32_t(representatives_.size());
    representatives_.push_back(p);
    cells_[key(cx, cy, cz)].push_back(g);
    return g;
  }
  size_t size() const { return representatives_.size(); }

 private:
  int64_t cell(float v) const { return int64_t(std::floor(double(v) / double(epsilon_))); }
  static uint64_t key(int64_t x, int64_t y, int64_t z) {
    uint64_t h = 1469598103934665603ull;
    for (int64_t v : {x, y, z}) h = (h ^ uint64_t(v)) * 1099511628211ull;
    return h;
  }
  float epsilon_;
  std::vector<Vec3> representatives_;
  std::unordered_map<uint64_t, std::vector<uint32_t>> cells_;  // hash collisions only cost a look
};

// A result vertex: the vertex it copies and its normal, bit for bit.
struct VertexKey {
  uint32_t source;
  uint32_t normal[3];
  bool operator==(const VertexKey& o) const {
    return source == o.source && std::memcmp(normal, o.normal, sizeof normal) == 0;
  }
};
struct VertexHash {
  size_t operator()(const VertexKey& k) const {
    uint64_t h = (1469598103934665603ull ^ k.source) * 1099511628211ull;
    for (uint32_t b : k.normal) h = (h ^ b) * 1099511628211ull;
    return size_t(h);
  }
};

}  // namespace

SmoothedNormals smooth_normals(const std::vector<Vec3>& positions,
                               const std::vector<Vec3>& fallback_normals,
                               const std::vector<uint32_t>& indices, float crease_degrees) {
  const size_t faces = indices.size() / 3;
  // Each face's area vector, turned to the side its corners' own normals give as outside
  // (winding and normals disagree in some files, and the renderer shades by the normals).
  std::vector<Vec3> area(faces), unit(faces);
  for (size_t f = 0; f < faces; ++f) {
    const uint32_t* t = &indices[3 * f];
    const Vec3 p0 = positions[t[0]];
    area[f] = cross(positions[t[1]] - p0, positions[t[2]] - p0);
    const Vec3 outside = fallback_normals[t[0]] + fallback_normals[t[1]] + fallback_normals[t[2]];
    if (dot(area[f], outside) < 0) area[f] = -area[f];
    unit[f] = normalize(area[f]);
  }
  // The faces around each position, as a CSR list. Positions closer than a millionth of
  // the mesh's size are one.
  Vec3 low = positions.empty() ? Vec3{} : positions[0], high = low;
  for (const Vec3& p : positions) {
    low = min(low, p);
    high = max(high, p);
  }
  PositionGroups groups(std::max(1e-6f * length(high - low), 1e-30f));
  std::vector<uint32_t> corner_group(indices.size());
  for (size_t c = 0; c < indices.size(); ++c)
    corner_group[c] = groups.group_of(positions[indices[c]]);
  std::vector<uint32_t> start(groups.size() + 1, 0), group_faces(indices.size());
  for (uint32_t g : corner_group) ++start[g + 1];
  for (size_t g = 0; g < groups.size(); ++g) start[g + 1] += start[g];
  std::vector<uint32_t> fill(start.begin(), start.end() - 1);
  for (size_t c = 0; c < indices.size(); ++c)
    group_faces[fill[corner_group[c]]++] = uint32_t(c / 3);

  const float cos_crease =
      float(std::cos(double(crease_degrees) * std::numbers::pi / 180.0)) - 1e-6f;
  SmoothedNormals out;
  out.indices.resize(indices.size());
  std::unordered_map<VertexKey, uint32_t, VertexHash> vertex_of;
  for (size_t c = 0; c < indices.size(); ++c) {
    const size_t f = c / 3;
    Vec3 n = fallback_normals[indices[c]];
    if (length(unit[f]) > 0) {
      Vec3 sum{};
      const uint32_t g = corner_group[c];
      for (uint32_t i = start[g]; i < start[g + 1]; ++i) {
        const uint32_t other = group_faces[i];
        // A face can touch a position twice only when degenerate; count it once.
        if (i > start[g] && group_faces[i - 1] == other) continue;
        if (dot(unit[f], unit[other]) >= cos_crease) sum = sum + area[other];
      }
      n = length(sum) > 0 ? normalize(sum) : unit[f];
    }
    VertexKey key{indices[c], {}};
    std::memcpy(key.normal, &n, sizeof key.normal);
    const auto [it, added] = vertex_of.try_emplace(key, uint32_t(out.source_vertex.size()));
    if (added) {
      out.source_vertex.push_back(indices[c]);
      out.normals.push_back(n);
    }
    out.indices[c] = it->second;
  }
  return out;
}

}  // namespace inkpass::render
