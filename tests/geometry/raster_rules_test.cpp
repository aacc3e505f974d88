// Rasterization rules of docs/design.md §3: coverage, the top-left rule, snapping, clipping, culling.
#include <cmath>
#include <functional>

#include <glm/gtc/matrix_transform.hpp>

#include "scene_gen/lcg.hpp"
#include "test_util.hpp"

namespace dsr {
namespace {

using test::make_scene;
using test::rasterize;
using test::settings;
using test::window_camera;

constexpr int W = 64, H = 64;

std::vector<uint32_t> coverage_of(const Scene &scene, int w = W, int h = H, GeometryCounters *c = nullptr) {
  GBuffer gb = rasterize(scene, window_camera(w, h), settings(w, h), {Layer::Coverage}, c);
  return {gb.coverage.begin(), gb.coverage.end()};
}

// A (n x n)-cell grid of shared vertices over [lo, hi]^2, two triangles per cell; `jitter`
// moves interior vertices by whole 1/256-pixel steps so that edges take every direction.
Scene grid_scene(int n, float lo, float hi, bool jitter) {
  std::vector<glm::vec3> v;
  gen::Lcg lcg{12345};
  auto next = [&] { return int((lcg.next() >> 16) % 513) - 256; }; // -1 .. +1 pixel in 1/256 steps
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      float x = lo + (hi - lo) * float(i) / float(n), y = lo + (hi - lo) * float(j) / float(n);
      if (jitter && i > 0 && j > 0 && i < n && j < n) {
        x += float(next()) / 256.0f;
        y += float(next()) / 256.0f;
      }
      v.emplace_back(x, y, 0.5f);
    }
  std::vector<uint32_t> idx;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const uint32_t a = uint32_t(j * (n + 1) + i), b = a + 1, c = a + uint32_t(n + 1), d = c + 1;
      // Alternate the diagonal so that both diagonal directions are exercised.
      if ((i + j) % 2) {
        idx.insert(idx.end(), {a, b, d, a, d, c});
      } else {
        idx.insert(idx.end(), {a, b, c, b, d, c});
      }
    }
  return make_scene(v, idx, /*double_sided=*/true);
}

TEST(RasterRules, SharedEdgeMeshCoversEverySampleExactlyOnce) {
  // Vertices on sample positions (x.5): many edges and vertices pass exactly through samples.
  for (bool jitter : {false, true}) {
    const auto cov = coverage_of(grid_scene(16, -3.5f, 68.5f, jitter));
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x)
        ASSERT_EQ(cov[size_t(y * W + x)], 1u) << "pixel " << x << "," << y << " jitter " << jitter;
  }
}

TEST(RasterRules, TopLeftRuleOnHorizontalVerticalAndDiagonalEdges) {
  // Triangle A has a top edge (y = 0.5) and a left edge (x = 0.5) through samples, and a
  // diagonal x + y = 9 through samples; B shares the diagonal and has right and bottom edges.
  const std::vector<glm::vec3> v = {{0.5f, 0.5f, 0.5f}, {8.5f, 0.5f, 0.5f}, {0.5f, 8.5f, 0.5f}, {8.5f, 8.5f, 0.5f}};
  const auto in_a = [](int px, int py) { return px + py <= 7; };
  const auto in_b = [](int px, int py) { return px <= 7 && py <= 7 && px + py >= 8; };
  for (const auto &[tri, inside] : std::vector<std::pair<std::vector<uint32_t>, std::function<bool(int, int)>>>{
           {{0, 1, 2}, in_a}, {{0, 2, 1}, in_a}, {{1, 3, 2}, in_b}, {{2, 3, 1}, in_b}}) {
    const auto cov = coverage_of(make_scene(v, tri, true));
    for (int y = 0; y < 12; ++y)
      for (int x = 0; x < 12; ++x)
        ASSERT_EQ(cov[size_t(y * W + x)], inside(x, y) ? 1u : 0u)
            << "pixel " << x << "," << y << " triangle " << tri[0] << tri[1] << tri[2];
  }
}

TEST(RasterRules, VertexOnSampleIsCoveredByExactlyOneTriangleOfAFan) {
  // Eight triangles around a vertex placed exactly on the sample of pixel (10, 10).
  std::vector<glm::vec3> v = {{10.5f, 10.5f, 0.5f}};
  for (int k = 0; k < 8; ++k) {
    const float a = float(k) * 0.785398163f;
    v.emplace_back(10.5f + 6.0f * std::round(std::cos(a) * 256.0f) / 256.0f,
                   10.5f + 6.0f * std::round(std::sin(a) * 256.0f) / 256.0f, 0.5f);
  }
  std::vector<uint32_t> idx;
  for (uint32_t k = 0; k < 8; ++k)
    idx.insert(idx.end(), {0, 1 + k, 1 + (k + 1) % 8});
  const auto cov = coverage_of(make_scene(v, idx, true));
  EXPECT_EQ(cov[10 * W + 10], 1u);
  for (int y = 7; y <= 13; ++y)
    for (int x = 7; x <= 13; ++x)
      EXPECT_LE(cov[size_t(y * W + x)], 1u) << x << "," << y;
}

TEST(RasterRules, VerticesSnapToOneTwoHundredFiftySixthPixel) {
  const auto square = [](float dx) {
    const std::vector<glm::vec3> v = {
        {0.5f + dx, 0.5f, 0.5f}, {4.5f, 0.5f, 0.5f}, {0.5f + dx, 4.5f, 0.5f}, {4.5f, 4.5f, 0.5f}};
    return make_scene(v, {0, 1, 2, 1, 3, 2}, true);
  };
  const auto exact = coverage_of(square(0.0f));
  EXPECT_EQ(exact[0], 1u); // sample on the left edge: covered
  // A quarter of a sub-pixel step rounds back onto the sample: identical coverage.
  EXPECT_EQ(coverage_of(square(1.0f / 1024.0f)), exact);
  // One whole step moves the left edge past the sample column x = 0.5.
  const auto moved = coverage_of(square(1.0f / 256.0f));
  for (int y = 0; y < 4; ++y) {
    EXPECT_EQ(moved[size_t(y * W)], 0u);
    EXPECT_EQ(moved[size_t(y * W + 1)], 1u);
  }
  // Three quarters of a step round to the nearest step, up: the same as one whole step.
  EXPECT_EQ(coverage_of(square(3.0f / 1024.0f)), moved);
}

TEST(RasterRules, ZeroAreaAndSliverTriangles) {
  GeometryCounters c;
  // Collinear after snapping: the middle vertex is off the line by less than half a step.
  auto cov = coverage_of(
      make_scene({{1.5f, 1.5f, 0.5f}, {30.5f, 1.5f + 1.0f / 1024.0f, 0.5f}, {60.5f, 1.5f, 0.5f}}, {0, 1, 2}, true), W,
      H, &c);
  EXPECT_EQ(c.triangles_degenerate, 1u);
  EXPECT_EQ(std::count(cov.begin(), cov.end(), 1u), 0);
  // A sliver one step high whose top edge runs through row 0's samples: covers only row 0.
  cov = coverage_of(
      make_scene({{0.5f, 0.5f, 0.5f}, {60.5f, 0.5f, 0.5f}, {0.5f, 0.5f + 1.0f / 256.0f, 0.5f}}, {0, 1, 2}, true), W, H,
      &c);
  EXPECT_EQ(c.triangles_degenerate, 0u);
  EXPECT_GT(cov[0], 0u);
  for (int y = 1; y < H; ++y)
    for (int x = 0; x < W; ++x)
      ASSERT_EQ(cov[size_t(y * W + x)], 0u);
  // A sliver between two sample rows covers nothing and is rejected before rasterization.
  cov = coverage_of(make_scene({{0.0f, 0.6f, 0.5f}, {64.0f, 0.6f, 0.5f}, {0.0f, 0.62f, 0.5f}}, {0, 1, 2}, true), W, H,
                    &c);
  EXPECT_EQ(std::count(cov.begin(), cov.end(), 0u), W * H);
  EXPECT_EQ(c.triangles_no_sample, 1u);
}

TEST(RasterRules, HugeTrianglesAreClippedToTheGuardBandAndStillCoverOnce) {
  const float big = 4.0e6f; // far beyond the 2^18-pixel guard band
  GeometryCounters c;
  const auto cov = coverage_of(make_scene({{-big, -big, 0.5f}, {big, -big, 0.5f}, {-big, big, 0.5f}, {big, big, 0.5f}},
                                          {0, 1, 2, 1, 3, 2}, true),
                               W, H, &c);
  EXPECT_EQ(c.triangles_clipped, 2u);
  for (int i = 0; i < W * H; ++i)
    ASSERT_EQ(cov[size_t(i)], 1u) << i;
}

// A camera at the origin looking down -Z.
Camera perspective_camera(float near = 0.1f, float far = 100.0f) {
  Camera cam;
  cam.world_to_camera = glm::mat4(1.0f);
  cam.projection = perspective_d3d(glm::radians(90.0f), 1.0f, near, far, false);
  cam.znear = near;
  cam.zfar = far;
  return cam;
}

TEST(RasterRules, TriangleCrossingTheNearPlaneMatchesRayCasting) {
  // A floor triangle (y = -1) reaching behind the camera: clipping must keep exactly the part
  // in front of the near plane. Compared with a ray cast through each sample.
  const glm::vec3 a(-30, -1, 10), b(30, -1, 10), c(0, -1, -60);
  Scene scene = make_scene({a, b, c}, {0, 1, 2}, true);
  GeometryCounters counters;
  const GBuffer gb = rasterize(scene, perspective_camera(), settings(W, H), {Layer::Coverage, Layer::Z}, &counters);
  EXPECT_EQ(counters.triangles_clipped, 1u);
  int checked = 0;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const glm::dvec3 dir((x + 0.5) / W * 2 - 1, 1 - (y + 0.5) / H * 2, -1.0);
      const bool hits_plane = dir.y < 0;
      const double t = hits_plane ? -1.0 / dir.y : 0;
      const glm::dvec3 p = t * dir;
      // Signed distances to the triangle's edges in the xz plane (inside: all positive).
      auto side = [&](glm::dvec3 u, glm::dvec3 v) {
        const glm::dvec2 e(v.x - u.x, v.z - u.z), q(p.x - u.x, p.z - u.z);
        return -(e.x * q.y - e.y * q.x) / glm::length(e);
      };
      const double d = std::min({side(a, b), side(b, c), side(c, a)});
      const double margin = 2.0 * t * 2.0 / H; // two pixel footprints at the hit distance
      const uint32_t covered = gb.coverage[size_t(y * W + x)];
      if (!hits_plane || d < -margin) {
        ASSERT_EQ(covered, 0u) << x << "," << y;
        ++checked;
      } else if (d > margin && -p.z > 0.1 * 1.01) {
        ASSERT_EQ(covered, 1u) << x << "," << y;
        // Snapping moves the plane by up to 1/256 pixel; on the floor (height 1) 1/Z changes by
        // 2 / H per pixel row, so Z moves by up to Z^2 * (2 / H) / 256.
        const double z = -p.z;
        EXPECT_NEAR(gb.plane(Layer::Z, 0)[size_t(y * W + x)], z, z * z * (2.0 / H) / 256.0 + 1e-6 * z);
        ++checked;
      }
    }
  EXPECT_GT(checked, W * H * 3 / 4);
}

TEST(RasterRules, TriangleBehindTheCameraCoversNothing) {
  GeometryCounters c;
  const GBuffer gb = rasterize(make_scene({{-1, -1, 5}, {1, -1, 5}, {0, 1, 5}}, {0, 1, 2}, true), perspective_camera(),
                               settings(W, H), {Layer::Coverage}, &c);
  EXPECT_EQ(std::count(gb.coverage.begin(), gb.coverage.end(), 0u), W * H);
  EXPECT_EQ(c.pixels_covered, 0u);
}

// Front faces are counter-clockwise as seen by the camera; a mirroring node reverses that.
TEST(RasterRules, BackFaceCullingHonoursWindingNegativeScaleAndDoubleSided) {
  const std::vector<glm::vec3> v = {{-1, -1, -5}, {1, -1, -5}, {0, 1, -5}}; // CCW seen from +Z
  const glm::mat4 mirror = glm::scale(glm::mat4(1.0f), glm::vec3(-1, 1, 1));
  struct Case {
    std::vector<uint32_t> idx;
    glm::mat4 world;
    bool double_sided;
    bool visible;
    bool back_face;
  };
  const std::vector<Case> cases = {
      {{0, 1, 2}, glm::mat4(1.0f), false, true, false}, {{0, 2, 1}, glm::mat4(1.0f), false, false, true},
      {{0, 1, 2}, mirror, false, true, false},          {{0, 2, 1}, mirror, false, false, true},
      {{0, 2, 1}, glm::mat4(1.0f), true, true, true},   {{0, 2, 1}, mirror, true, true, true},
  };
  for (size_t i = 0; i < cases.size(); ++i) {
    const Case &k = cases[i];
    GeometryCounters c;
    const GBuffer gb = rasterize(make_scene(v, k.idx, k.double_sided, k.world), perspective_camera(), settings(W, H),
                                 {Layer::N, Layer::Ng}, &c);
    EXPECT_EQ(c.pixels_covered > 0, k.visible) << "case " << i;
    EXPECT_EQ(c.triangles_backface, k.visible ? 0u : 1u) << "case " << i;
    if (k.visible) {
      // Normals are flipped on back faces, so they always face the camera (+Z).
      const size_t centre = size_t(H / 2 * W + W / 2);
      EXPECT_GT(gb.plane(Layer::Ng, 2)[centre], 0.99f) << "case " << i;
      EXPECT_GT(gb.plane(Layer::N, 2)[centre], 0.99f) << "case " << i;
    }
  }
}

TEST(RasterRules, DepthTestKeepsTheNearerAndTheEarlierOnTies) {
  // Two full-screen quads: the second is nearer, then a third at the same depth as the second.
  std::vector<glm::vec3> v;
  for (float z : {0.7f, 0.3f, 0.3f})
    for (glm::vec2 p : {glm::vec2(-1, -1), glm::vec2(W + 1, -1), glm::vec2(-1, H + 1), glm::vec2(W + 1, H + 1)})
      v.emplace_back(p, z);
  std::vector<uint32_t> idx;
  for (uint32_t q = 0; q < 3; ++q)
    idx.insert(idx.end(), {4 * q, 4 * q + 1, 4 * q + 2, 4 * q + 1, 4 * q + 3, 4 * q + 2});
  const GBuffer gb = rasterize(make_scene(v, idx, true), window_camera(W, H), settings(W, H), {Layer::Id});
  for (int i = 0; i < W * H; ++i) {
    ASSERT_TRUE(gb.id[0][size_t(i)] == 2u || gb.id[0][size_t(i)] == 3u) << i; // the second quad's triangles
    ASSERT_FLOAT_EQ(gb.depth[size_t(i)], 0.3f);
  }
}

TEST(RasterRules, ReversedZKeepsTheSameVisibleSurfaces) {
  // Two interpenetrating quads: the visible one changes across the image.
  const Scene scene = make_scene(
      {{-3, -3, -4}, {3, -3, -8}, {-3, 3, -4}, {3, 3, -8}, {-3, -3, -7}, {3, -3, -3}, {-3, 3, -7}, {3, 3, -3}},
      {0, 1, 2, 1, 3, 2, 4, 5, 6, 5, 7, 6}, true);
  Camera normal = perspective_camera(0.5f, 20.0f), reversed = normal;
  reversed.projection = perspective_d3d(glm::radians(90.0f), 1.0f, 0.5f, 20.0f, true);
  reversed.reversed_z = true;
  const GBuffer a = rasterize(scene, normal, settings(W, H), {Layer::Id});
  const GBuffer b = rasterize(scene, reversed, settings(W, H), {Layer::Id});
  EXPECT_EQ(a.id[0], b.id[0]);
  EXPECT_NE(std::count(a.id[0].begin(), a.id[0].end(), 0u) + std::count(a.id[0].begin(), a.id[0].end(), 1u), 0);
  EXPECT_NE(std::count(a.id[0].begin(), a.id[0].end(), 2u) + std::count(a.id[0].begin(), a.id[0].end(), 3u), 0);
  for (size_t i = 0; i < a.depth.size(); ++i) {
    if (a.id[0][i] != kNoHit) {
      EXPECT_GT(b.depth[i], 0.0f); // reversed: 0 is the far clear value
    }
  }
}

TEST(RasterRules, ResultIsIndependentOfTileSizeAndThreadCount) {
  const Scene scene = grid_scene(24, -10.0f, 150.0f, true);
  RenderSettings a = settings(128, 96, 8), b = settings(128, 96, 32);
  a.threads = 1;
  b.threads = 8;
  const GBuffer ga = rasterize(scene, window_camera(128, 96), a, {Layer::Id, Layer::Coverage, Layer::Z});
  const GBuffer gb = rasterize(scene, window_camera(128, 96), b, {Layer::Id, Layer::Coverage, Layer::Z});
  for (int c = 0; c < 3; ++c)
    EXPECT_EQ(ga.id[size_t(c)], gb.id[size_t(c)]);
  EXPECT_EQ(ga.coverage, gb.coverage);
  EXPECT_EQ(ga.depth, gb.depth);
  RenderSettings c = settings(128, 96, 16);
  c.threads = 3;
  EXPECT_EQ(rasterize(scene, window_camera(128, 96), c, {Layer::Id}).id[0], ga.id[0]);
}

} // namespace
} // namespace dsr
