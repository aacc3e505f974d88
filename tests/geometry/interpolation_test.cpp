// Depth and perspective-correct attributes on a tilted plane against closed-form ray casting.
#include <cmath>

#include "test_util.hpp"

namespace dsr {
namespace {

constexpr int W = 96, H = 64;
const glm::dvec3 kPlanePoint(0.0, 0.0, -5.0);
const glm::dvec3 kPlaneNormal = glm::normalize(glm::dvec3(0.4, 0.25, 1.0));

// The camera sits at the origin looking down -Z with a 90-degree vertical field of view.
glm::dvec3 ray_dir(double wx, double wy) {
  const double aspect = double(W) / H;
  return {(wx / W * 2.0 - 1.0) * aspect, 1.0 - wy / H * 2.0, -1.0};
}

glm::dvec3 hit(double wx, double wy) {
  const glm::dvec3 d = ray_dir(wx, wy);
  return d * (glm::dot(kPlanePoint, kPlaneNormal) / glm::dot(d, kPlaneNormal));
}

TEST(Interpolation, DepthPositionAndUvArePerspectiveCorrect) {
  // A quad on the plane, far larger than the view, with TEXCOORD_0 = world (x, y).
  std::vector<glm::vec3> v;
  for (glm::dvec2 c : {glm::dvec2(-200, -200), glm::dvec2(200, -200), glm::dvec2(-200, 200), glm::dvec2(200, 200)}) {
    const double z = kPlanePoint.z - (kPlaneNormal.x * c.x + kPlaneNormal.y * c.y) / kPlaneNormal.z;
    v.emplace_back(glm::vec3(glm::dvec3(c, z)));
  }
  Scene scene = test::make_scene(v, {0, 1, 2, 1, 3, 2});
  for (const auto &p : v)
    scene.primitives[0].texcoords[0].emplace_back(p.x, p.y);
  Camera cam;
  cam.projection = perspective_d3d(glm::radians(90.0f), float(W) / H, 0.5f, 500.0f, false);
  cam.znear = 0.5f;
  cam.zfar = 500.0f;
  const GBuffer gb = test::rasterize(scene, cam, test::settings(W, H), {Layer::Z, Layer::P, Layer::UV});
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const size_t i = size_t(y * W + x);
      const double sx = x + 0.5, sy = y + 0.5;
      const glm::dvec3 p = hit(sx, sy);
      // Vertices snap by up to 1/512 pixel, which can move the rasterized plane by about as much
      // as moving the sample by 1/256 pixel; plus float32 rounding of the result.
      const double step = 1.0 / 256.0;
      const glm::dvec3 slack =
          glm::abs(hit(sx + step, sy) - p) + glm::abs(hit(sx, sy + step) - p) + glm::abs(p) * 4e-7 + glm::dvec3(1e-7);
      ASSERT_NEAR(gb.plane(Layer::Z, 0)[i], -p.z, slack.z) << x << "," << y;
      for (int c = 0; c < 3; ++c)
        ASSERT_NEAR(gb.plane(Layer::P, c)[i], p[c], slack[c]) << x << "," << y << " P." << c;
      ASSERT_NEAR(gb.plane(Layer::UV, 0)[i], p.x, slack.x) << x << "," << y;
      ASSERT_NEAR(gb.plane(Layer::UV, 1)[i], p.y, slack.y) << x << "," << y;
      // Window depth is the projection of the hit point, interpolated linearly in screen space.
      const glm::dvec4 clip = glm::dmat4(cam.projection) * glm::dvec4(p, 1.0);
      const double zd = clip.z / clip.w;
      const glm::dvec4 clip2 = glm::dmat4(cam.projection) * glm::dvec4(hit(sx + step, sy + step), 1.0);
      ASSERT_NEAR(gb.depth[i], zd, std::abs(clip2.z / clip2.w - zd) + 1e-6) << x << "," << y;
    }
}

// A double-sided triangle seen from either side: its vertex normals (the face normal of its
// declared winding) are flipped with Ng on the back face, so that N and Ng both face the viewer.
TEST(Interpolation, BackFacesOfDoubleSidedMaterialsTurnTheirNormalsToTheViewer) {
  constexpr int W = 16, H = 16;
  for (bool reversed_winding : {false, true}) {
    std::vector<glm::vec3> v = {{2, 2, 0.5f}, {14, 2, 0.5f}, {2, 14, 0.5f}};
    if (reversed_winding) std::swap(v[1], v[2]);
    Scene scene = test::make_scene(v, {0, 1, 2}, /*double_sided=*/true);
    const glm::vec3 face = glm::normalize(glm::cross(v[1] - v[0], v[2] - v[0]));
    scene.primitives[0].normals.assign(3, face);
    const GBuffer gb = test::rasterize(scene, test::window_camera(W, H), test::settings(W, H), {Layer::N, Layer::Ng});
    const size_t i = 4 * W + 4; // inside
    ASSERT_TRUE(gb.covered(i));
    const glm::vec3 n(gb.plane(Layer::N, 0)[i], gb.plane(Layer::N, 1)[i], gb.plane(Layer::N, 2)[i]);
    const glm::vec3 ng(gb.plane(Layer::Ng, 0)[i], gb.plane(Layer::Ng, 1)[i], gb.plane(Layer::Ng, 2)[i]);
    EXPECT_GT(glm::dot(n, ng), 0.999f) << "reversed " << reversed_winding;
    // The window camera's z is window depth: the viewer is towards -z.
    EXPECT_FLOAT_EQ(ng.z, -1.0f) << "reversed " << reversed_winding;
  }
}

} // namespace
} // namespace dsr
