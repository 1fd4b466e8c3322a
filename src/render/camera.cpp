#include "render/camera.h"

#include <algorithm>
#include <cmath>

namespace inkpass::render {

CameraFrame camera_frame(const Camera& c, int width, int height) {
  const auto& m = c.camera_to_world.m;
  CameraFrame f;
  f.origin = {m[0][3], m[1][3], m[2][3]};
  f.right = normalize(Vec3{m[0][0], m[1][0], m[2][0]});
  f.up = normalize(Vec3{m[0][1], m[1][1], m[2][1]});
  f.forward = normalize(Vec3{-m[0][2], -m[1][2], -m[2][2]});
  f.tan_half_y = std::tan(0.5f * c.vertical_fov);
  f.tan_half_x = f.tan_half_y * float(width) / float(height);
  f.width = width;
  f.height = height;
  return f;
}

Camera look_at_camera(Vec3 position, Vec3 target, Vec3 up, float vertical_fov) {
  const Vec3 forward = normalize(target - position);
  Vec3 right = normalize(cross(forward, up));
  if (length(right) == 0) right = normalize(cross(forward, Vec3{0, 0, 1}));  // up || forward
  const Vec3 true_up = cross(right, forward);
  Camera camera;
  camera.name = "look-at";
  auto& m = camera.camera_to_world.m;
  // Columns: camera +X = right, +Y = up, +Z = -forward; translation = position.
  m[0] = {right.x, true_up.x, -forward.x, position.x};
  m[1] = {right.y, true_up.y, -forward.y, position.y};
  m[2] = {right.z, true_up.z, -forward.z, position.z};
  m[3] = {0, 0, 0, 1};
  camera.vertical_fov = vertical_fov;
  return camera;
}

namespace {
Vec3 centre(const Scene& s) {
  return (s.bounds_min + s.bounds_max) * 0.5f;
}
float radius(const Scene& s) {
  return std::max(length(s.bounds_max - s.bounds_min) * 0.5f, 1e-6f);
}
}  // namespace

Camera choose_camera(const Scene& scene, float aspect, const CameraOverride& o) {
  Camera camera;
  if (!scene.cameras.empty()) {
    camera = scene.cameras.front();
  } else {
    // Frame the bounding sphere in the narrower of the two fields of view, from a 3/4 view.
    const float fov = 0.6911f;
    const float half = 0.5f * std::min(fov, 2 * std::atan(std::tan(0.5f * fov) * aspect));
    const float distance = radius(scene) / std::sin(half) * 1.05f;
    const Vec3 direction = normalize(Vec3{0.55f, 0.45f, 1.0f});
    camera = look_at_camera(centre(scene) + direction * distance, centre(scene), {0, 1, 0}, fov);
    camera.name = "framed";
  }
  if (o.position || o.look_at || o.up) {
    const Vec3 position = o.position.value_or(camera_frame(camera).origin);
    const Vec3 target =
        o.look_at.value_or(o.position ? centre(scene) : position + camera_frame(camera).forward);
    const Vec3 up = o.up.value_or(Vec3{0, 1, 0});
    const float fov = camera.vertical_fov;
    const std::string name = camera.name;
    camera = look_at_camera(position, target, up, fov);
    camera.name = name + " (overridden)";
  }
  if (o.vertical_fov_degrees) camera.vertical_fov = *o.vertical_fov_degrees * 3.14159265f / 180.0f;
  return camera;
}

Camera orbit_camera(const Camera& camera, const Scene& scene, float degrees) {
  const float a = degrees * 3.14159265358979f / 180.0f;
  const Vec3 c = centre(scene);
  Mat4 rotate;  // about +Y
  rotate.m[0] = {std::cos(a), 0, std::sin(a), 0};
  rotate.m[2] = {-std::sin(a), 0, std::cos(a), 0};
  Camera out = camera;
  out.camera_to_world = Mat4::translate(c) * rotate * Mat4::translate(-c) * camera.camera_to_world;
  return out;
}

float pixel_footprint(const Camera& camera, int height, Vec3 point) {
  const float depth =
      std::max(dot(point - camera_frame(camera).origin, camera_frame(camera).forward), 1e-6f);
  return 2.0f * depth * std::tan(0.5f * camera.vertical_fov) / float(std::max(height, 1));
}

Mat4 world_to_camera(const Camera& camera) {
  return camera.camera_to_world.inverse();
}

Mat4 world_to_ndc(const Camera& camera, float aspect) {
  // OpenGL-style projection (w = -z_camera) without a far plane: x,y land in [-1,1].
  const float f = 1.0f / std::tan(0.5f * camera.vertical_fov);
  Mat4 projection;
  projection.m[0] = {f / aspect, 0, 0, 0};
  projection.m[1] = {0, f, 0, 0};
  projection.m[2] = {0, 0, -1, -2 * std::max(camera.near_clip, 1e-3f)};
  projection.m[3] = {0, 0, -1, 0};
  return projection * world_to_camera(camera);
}

Mat4 world_to_camera_exr(const Camera& camera) {
  Mat4 flip_z;  // right-handed -Z forward to left-handed +Z forward
  flip_z.m[2] = {0, 0, -1, 0};
  return flip_z * world_to_camera(camera);
}

Mat4 world_to_ndc_exr(const Camera& camera, float aspect) {
  // x' = (x + 1) / 2 and y' = (1 - y) / 2 of the [-1, 1] NDC, in homogeneous form:
  // x' w = (x w + w) / 2, y' w = (w - y w) / 2.
  Mat4 to_top_left;
  to_top_left.m[0] = {0.5f, 0, 0, 0.5f};
  to_top_left.m[1] = {0, -0.5f, 0, 0.5f};
  to_top_left.m[2] = {0, 0, 1, 0};
  to_top_left.m[3] = {0, 0, 0, 1};
  // The w row (w = -z_camera) is the fourth row of the projection: apply the remap to the
  // clip coordinates, before the divide.
  return to_top_left * world_to_ndc(camera, aspect);
}

}  // namespace inkpass::render
