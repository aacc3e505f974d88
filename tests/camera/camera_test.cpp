// Direct3D clip space: depth 0 at near and 1 at far (reversed: 1 and 0); auto-framing.
#include <limits>

#include <gtest/gtest.h>

#include "dsr/camera.hpp"

namespace dsr {
namespace {

float ndc_z(const glm::mat4 &p, float view_z) {
  const glm::vec4 c = p * glm::vec4(0.0f, 0.0f, view_z, 1.0f);
  return c.z / c.w;
}

TEST(Camera, PerspectiveDepthRange) {
  const glm::mat4 p = perspective_d3d(1.0f, 1.5f, 0.1f, 100.0f, false);
  EXPECT_NEAR(ndc_z(p, -0.1f), 0.0f, 1e-6f);
  EXPECT_NEAR(ndc_z(p, -100.0f), 1.0f, 1e-6f);
  const glm::mat4 r = perspective_d3d(1.0f, 1.5f, 0.1f, 100.0f, true);
  EXPECT_NEAR(ndc_z(r, -0.1f), 1.0f, 1e-6f);
  EXPECT_NEAR(ndc_z(r, -100.0f), 0.0f, 1e-6f);
  const float inf = std::numeric_limits<float>::infinity();
  const glm::mat4 i = perspective_d3d(1.0f, 1.5f, 0.1f, inf, false);
  EXPECT_NEAR(ndc_z(i, -0.1f), 0.0f, 1e-6f);
  EXPECT_LT(ndc_z(i, -1e6f), 1.0f);
  EXPECT_GT(ndc_z(i, -1e6f), 0.9999f);
  const glm::mat4 ri = perspective_d3d(1.0f, 1.5f, 0.1f, inf, true);
  EXPECT_NEAR(ndc_z(ri, -0.1f), 1.0f, 1e-6f);
  EXPECT_GT(ndc_z(ri, -1e6f), 0.0f);
  EXPECT_LT(ndc_z(ri, -1e6f), 1e-6f);
}

TEST(Camera, OrthographicDepthRange) {
  const glm::mat4 p = orthographic_d3d(2.0f, 1.0f, 1.0f, 11.0f, false);
  EXPECT_NEAR(ndc_z(p, -1.0f), 0.0f, 1e-6f);
  EXPECT_NEAR(ndc_z(p, -11.0f), 1.0f, 1e-6f);
  EXPECT_NEAR((p * glm::vec4(2.0f, 1.0f, -5.0f, 1.0f)).x, 1.0f, 1e-6f);
}

TEST(Camera, AutoFramingKeepsTheWholeBoundingBoxInView) {
  Scene scene;
  scene.bounds.extend(glm::vec3(-3, 0, -1));
  scene.bounds.extend(glm::vec3(5, 2, 1));
  for (auto [w, h] : {std::pair{1280, 720}, std::pair{300, 900}}) {
    const Camera cam = make_camera(scene, {}, w, h);
    EXPECT_EQ(cam.source, "auto-framed");
    for (int i = 0; i < 8; ++i) {
      const glm::vec3 corner(i & 1 ? 5 : -3, i & 2 ? 2 : 0, i & 4 ? 1 : -1);
      const glm::vec4 c = cam.world_to_clip() * glm::vec4(corner, 1.0f);
      EXPECT_LE(std::abs(c.x), c.w);
      EXPECT_LE(std::abs(c.y), c.w);
      EXPECT_GE(c.z, 0.0f);
      EXPECT_LE(c.z, c.w);
    }
  }
}

TEST(Camera, EyeTargetLooksAtTheTarget) {
  Scene scene;
  scene.bounds.extend(glm::vec3(-1));
  scene.bounds.extend(glm::vec3(1));
  CameraRequest req;
  req.eye = glm::vec3(0, 0, 10);
  req.target = glm::vec3(0, 0, 0);
  const Camera cam = make_camera(scene, req, 100, 100);
  const glm::vec4 c = cam.world_to_clip() * glm::vec4(0, 0, 0, 1);
  EXPECT_NEAR(c.x / c.w, 0.0f, 1e-6f);
  EXPECT_NEAR(c.y / c.w, 0.0f, 1e-6f);
  EXPECT_NEAR(glm::distance(cam.eye(), glm::vec3(0, 0, 10)), 0.0f, 1e-5f);
}

} // namespace
} // namespace dsr
