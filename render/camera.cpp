#include "render/camera.h"

#include <cmath>
#include <numbers>

#include <Eigen/Geometry>

namespace mpsfx::render {

void Camera::basis(Eigen::Vector3f& f, Eigen::Vector3f& r, Eigen::Vector3f& u) const {
  f = (target - position).normalized();
  r = f.cross(up).normalized();
  u = r.cross(f);
}

static float tan_half_fov(float fov_y_deg) {
  return static_cast<float>(std::tan(0.5 * fov_y_deg * std::numbers::pi / 180.0));
}

Eigen::Vector3f Camera::ray_direction(float px, float py) const {
  Eigen::Vector3f f, r, u;
  basis(f, r, u);
  const float t = tan_half_fov(fov_y_deg), aspect = static_cast<float>(width) / static_cast<float>(height);
  const float sx = (2.0f * px / static_cast<float>(width) - 1.0f) * t * aspect;
  const float sy = (1.0f - 2.0f * py / static_cast<float>(height)) * t;
  return (f + sx * r + sy * u).normalized();
}

bool Camera::project(const Eigen::Vector3f& p, Eigen::Vector2f& pixel) const {
  Eigen::Vector3f f, r, u;
  basis(f, r, u);
  const Eigen::Vector3f d = p - position;
  const float z = d.dot(f);
  if (z <= 0.0f) return false;
  const float t = tan_half_fov(fov_y_deg), aspect = static_cast<float>(width) / static_cast<float>(height);
  const float sx = d.dot(r) / z / (t * aspect), sy = d.dot(u) / z / t;
  pixel = {0.5f * (sx + 1.0f) * static_cast<float>(width), 0.5f * (1.0f - sy) * static_cast<float>(height)};
  return true;
}

Eigen::Matrix4f Camera::view_matrix() const {
  Eigen::Vector3f f, r, u;
  basis(f, r, u);
  Eigen::Matrix4f v = Eigen::Matrix4f::Identity();
  v.block<1, 3>(0, 0) = r.transpose();
  v.block<1, 3>(1, 0) = u.transpose();
  v.block<1, 3>(2, 0) = -f.transpose();
  v(0, 3) = -r.dot(position);
  v(1, 3) = -u.dot(position);
  v(2, 3) = f.dot(position);
  return v;
}

Eigen::Matrix4f Camera::projection_matrix(float n, float fa) const {
  const float t = tan_half_fov(fov_y_deg), aspect = static_cast<float>(width) / static_cast<float>(height);
  Eigen::Matrix4f p = Eigen::Matrix4f::Zero();
  p(0, 0) = 1.0f / (t * aspect);
  p(1, 1) = 1.0f / t;
  p(2, 2) = -(fa + n) / (fa - n);
  p(2, 3) = -2.0f * fa * n / (fa - n);
  p(3, 2) = -1.0f;
  return p;
}

}  // namespace mpsfx::render
