#pragma once
// A pinhole camera shared by both renderers: the path tracer's primary rays and the OpenGL view/projection
// matrices describe the same mapping from world points to pixels (tests check this).
#include <Eigen/Core>

namespace mpsfx::render {

struct Camera {
  Eigen::Vector3f position{0.0f, 0.0f, 5.0f};
  Eigen::Vector3f target{0.0f, 0.0f, 0.0f};
  Eigen::Vector3f up{0.0f, 1.0f, 0.0f};
  float fov_y_deg = 40.0f;  // vertical field of view
  int width = 1280, height = 720;

  // Orthonormal basis: forward (towards the target), right, and the true up.
  void basis(Eigen::Vector3f& forward, Eigen::Vector3f& right, Eigen::Vector3f& true_up) const;
  // Unit direction through image point (px, py) in pixels; (0, 0) is the top-left corner of the image.
  Eigen::Vector3f ray_direction(float px, float py) const;
  // Image coordinates (pixels, top-left origin) of a world point in front of the camera; false if behind it.
  bool project(const Eigen::Vector3f& p, Eigen::Vector2f& pixel) const;
  // OpenGL matrices (column-major, right-handed eye space looking down -z, clip depth in [near, far]).
  Eigen::Matrix4f view_matrix() const;
  Eigen::Matrix4f projection_matrix(float near_plane, float far_plane) const;
};

}  // namespace mpsfx::render
