// One camera, two renderers: the path tracer's primary rays and the OpenGL matrices map world points to the same
// pixels.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "render/camera.h"

using namespace mpsfx::render;

namespace {
Camera cam() {
  Camera c;
  c.position = {0.3f, 1.2f, 2.5f};
  c.target = {-0.1f, 0.2f, 0.0f};
  c.fov_y_deg = 35.0f;
  c.width = 320;
  c.height = 180;
  return c;
}
}  // namespace

TEST(Camera, ProjectInvertsRayDirection) {
  const Camera c = cam();
  for (float px : {0.0f, 17.5f, 160.0f, 319.0f})
    for (float py : {0.0f, 90.0f, 179.5f}) {
      const Eigen::Vector3f p = c.position + 3.7f * c.ray_direction(px, py);
      Eigen::Vector2f back;
      ASSERT_TRUE(c.project(p, back));
      EXPECT_NEAR(back.x(), px, 1e-3f);
      EXPECT_NEAR(back.y(), py, 1e-3f);
    }
  Eigen::Vector2f px;
  EXPECT_FALSE(c.project(c.position - (c.target - c.position), px));  // behind the camera
}

TEST(Camera, CentreRayHitsTheTargetAndFovIsVertical) {
  const Camera c = cam();
  EXPECT_NEAR((c.ray_direction(160, 90) - (c.target - c.position).normalized()).norm(), 0.0f, 1e-6f);
  // Top and bottom edge rays are fov apart.
  const float a = std::acos(c.ray_direction(160, 0).dot(c.ray_direction(160, 180)));
  EXPECT_NEAR(a * 180.0f / 3.14159265f, 35.0f, 1e-3f);
}

TEST(Camera, OpenGlMatricesAgreeWithProject) {
  const Camera c = cam();
  const Eigen::Matrix4f vp = c.projection_matrix(0.01f, 100.0f) * c.view_matrix();
  for (const Eigen::Vector3f& p : {Eigen::Vector3f(0, 0, 0), Eigen::Vector3f(0.5f, -0.2f, 0.4f),
                                   Eigen::Vector3f(-1, 1, -2)}) {
    const Eigen::Vector4f clip = vp * p.homogeneous();
    ASSERT_GT(clip.w(), 0.0f);
    const float ndc_x = clip.x() / clip.w(), ndc_y = clip.y() / clip.w();
    // Window coordinates: OpenGL's y runs up, image rows run down.
    const Eigen::Vector2f gl((ndc_x + 1) * 0.5f * c.width, (1 - (ndc_y + 1) * 0.5f) * c.height);
    Eigen::Vector2f px;
    ASSERT_TRUE(c.project(p, px));
    EXPECT_NEAR(gl.x(), px.x(), 1e-3f);
    EXPECT_NEAR(gl.y(), px.y(), 1e-3f);
    EXPECT_GT(clip.z() / clip.w(), -1.0f);
    EXPECT_LT(clip.z() / clip.w(), 1.0f);
  }
}
