#pragma once
// Cameras: from the file, from --camera overrides, or framed on the scene bounds; the
// turntable orbit; and the matrices written to the EXR header.

#include <optional>

#include "render/scene.h"

namespace inkpass::render {

struct CameraOverride {
  std::optional<Vec3> position;
  std::optional<Vec3> look_at;
  std::optional<Vec3> up;
  std::optional<float> vertical_fov_degrees;
};

// A camera looking at `target` from `position`.
Camera look_at_camera(Vec3 position, Vec3 target, Vec3 up, float vertical_fov);

// The camera to render with: the file's first camera, else one that frames the bounds
// from the front, above and to the right; then the override applied on top.
Camera choose_camera(const Scene& scene, float aspect, const CameraOverride& override);

// The camera orbited about the vertical axis (+Y) through the scene's bounds centre.
Camera orbit_camera(const Camera& camera, const Scene& scene, float degrees);

// World-space size of one pixel (of an image `height` pixels tall) at `point`'s depth.
float pixel_footprint(const Camera& camera, int height, Vec3 point);

// Column-vector matrices: camera space (-Z forward, glTF) and NDC ([-1,1]^2, +Y up, the
// perspective divide applied by Mat4::transform_point).
Mat4 world_to_camera(const Camera& camera);
Mat4 world_to_ndc(const Camera& camera, float aspect);

}  // namespace inkpass::render
