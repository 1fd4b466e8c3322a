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

// The camera's frame in world space, and the primary-ray direction through any point of an
// image of width x height pixels: one definition for the renderer, framing and benchmarks.
struct CameraFrame {
  Vec3 origin;
  Vec3 right, up, forward;  // unit vectors
  float tan_half_x = 0, tan_half_y = 0;
  int width = 1, height = 1;

  // px, py in pixels from the image's top-left corner; not unit length.
  Vec3 direction(float px, float py) const {
    const float sx = (2.0f * px / float(width) - 1.0f) * tan_half_x;
    const float sy = (1.0f - 2.0f * py / float(height)) * tan_half_y;
    return forward + right * sx + up * sy;
  }
};
CameraFrame camera_frame(const Camera& camera, int width = 1, int height = 1);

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

// The same as OpenEXR's standard attributes define them (ImfStandardAttributes.h, as
// RenderMan): camera space left-handed, +X right, +Y up, +Z the viewing direction (so a
// point's z is its planar depth, the Z AOV); NDC (0, 0) at the display window's top-left
// corner and (1, 1) at its bottom-right, +Y down, after the perspective divide.
Mat4 world_to_camera_exr(const Camera& camera);
Mat4 world_to_ndc_exr(const Camera& camera, float aspect);

}  // namespace inkpass::render
