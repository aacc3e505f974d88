// The fast settings that time_vs_error measures, each against what it approximates: octahedral
// normals and position-from-depth against float32 storage, float shading against double.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "dsr/load_gltf.hpp"
#include "dsr/render.hpp"
#include "test_util.hpp"

namespace dsr {
namespace {

// 2x16-bit octahedral normals: the largest angle between a unit vector and its decoded encoding,
// over 200,000 random directions and the axes, is below 0.005 degrees (measured: 0.0037; a
// coordinate step is 1/32767, stretched up to about 4x on the sphere near the octahedron's edges).
TEST(GBufferFormat, OctahedralNormalsRoundTripWithinTheirQuantization) {
  std::mt19937 rng(3);
  std::normal_distribution<float> g;
  double largest = 0.0, sum = 0.0;
  int count = 0;
  auto check = [&](glm::vec3 n) {
    n = glm::normalize(n);
    const glm::vec3 d = oct_decode_snorm16(oct_encode_snorm16(n));
    ASSERT_NEAR(glm::length(d), 1.0f, 1e-6f);
    const double angle =
        std::atan2(double(glm::length(glm::cross(n, d))), double(glm::dot(n, d))) * 180.0 / kPi<double>;
    largest = std::max(largest, angle);
    sum += angle;
    ++count;
  };
  for (int i = 0; i < 200000; ++i)
    check({g(rng), g(rng), g(rng)});
  for (glm::vec3 axis : {glm::vec3(1, 0, 0), glm::vec3(0, -1, 0), glm::vec3(0, 0, 1), glm::vec3(0, 0, -1)})
    check(axis);
  EXPECT_LT(largest, 0.005);
  EXPECT_GT(sum / count, 1e-4) << "nothing was quantized";
  EXPECT_EQ(oct_decode_snorm16(oct_encode_snorm16(glm::vec3(0.0f))), glm::vec3(0, 0, 1));
}

RenderOutput render_helmet(const Scene &scene, test::LitSettings s) {
  s.width = 160;
  s.height = 120;
  s.aovs = {Layer::P, Layer::N};
  RenderStats stats;
  return render(scene, s, stats);
}

// Positions rebuilt from the D32 depth agree with the interpolated ones within what rasterization
// resolves: |dP| <= 4 ulp(depth) d^2 / n (the depth's quantization, dd/dz = d^2 / n at viewing
// distance d) + 2 s / max(|N.V|, 0.05) (the depth buffer holds the plane of the snapped triangle,
// whose vertices moved by up to s = 1/512 pixel's footprint, the stored position the unsnapped
// surface; on a slope that moves depth by s / |N.V|) + 1e-6 (|eye| + d) (the float transform), at
// 99% of the pixels and within 4 times that everywhere.
TEST(GBufferFormat, PositionFromDepthAndOctahedralNormalsStayNearTheStoredValues) {
  const Scene scene = load_gltf(test::scene_file("DamagedHelmet"));
  test::LitSettings s;
  s.height = 120; // render_helmet's
  const RenderOutput stored = render_helmet(scene, s);
  s.gbuffer_format = {NormalEncoding::Octahedral16, PositionSource::FromDepth};
  const RenderOutput compact = render_helmet(scene, s);
  const GBuffer &a = stored.gbuffer, &b = compact.gbuffer;
  const glm::vec3 eye = stored.camera.eye();
  const double n = stored.camera.znear;
  size_t checked = 0, over = 0;
  double worst_ratio = 0.0;
  for (size_t i = 0; i < a.pixel_count(); ++i) {
    if (!a.covered(i)) continue;
    ASSERT_EQ(a.depth[i], b.depth[i]);
    const glm::vec3 pa(a.plane(Layer::P, 0)[i], a.plane(Layer::P, 1)[i], a.plane(Layer::P, 2)[i]);
    const glm::vec3 pb(b.plane(Layer::P, 0)[i], b.plane(Layer::P, 1)[i], b.plane(Layer::P, 2)[i]);
    const double d = glm::length(pa - eye);
    const double ulp = std::nextafter(a.depth[i], 2.0f) - a.depth[i];
    const glm::vec3 na(a.plane(Layer::N, 0)[i], a.plane(Layer::N, 1)[i], a.plane(Layer::N, 2)[i]);
    const double snap = d * 2.0 * std::tan(0.5 * s.camera.yfov_degrees * kPi<double> / 180.0) / s.height / 512.0;
    const double nov = std::abs(glm::dot(na, glm::normalize(eye - pa)));
    const double bound = 4.0 * ulp * d * d / n + 2.0 * snap / std::max(nov, 0.05) + 1e-6 * (glm::length(eye) + d);
    worst_ratio = std::max(worst_ratio, double(glm::length(pa - pb)) / bound);
    over += double(glm::length(pa - pb)) > bound;
    const glm::vec3 nb(b.plane(Layer::N, 0)[i], b.plane(Layer::N, 1)[i], b.plane(Layer::N, 2)[i]);
    const double angle = std::atan2(double(glm::length(glm::cross(na, nb))), double(glm::dot(na, nb)));
    ASSERT_LT(angle * 180.0 / kPi<double>, 0.005) << i;
    ++checked;
  }
  EXPECT_GT(checked, 2000u);
  EXPECT_LE(over, checked / 100);
  EXPECT_LE(worst_ratio, 4.0);
  EXPECT_GT(worst_ratio, 0.0) << "the rebuilt positions equal the stored ones: nothing was rebuilt";
}

// Float shading (the Highway kernel) against double (evaluate_light<double>) on a real scene with
// textures, 16 point lights and shadows: within 1e-4 relative per pixel where the pixel is not
// near black.
TEST(Precision, FloatShadingIsWithinItsToleranceOfDouble) {
  const Scene scene = load_gltf(test::scene_file("DamagedHelmet"));
  test::LitSettings s;
  s.width = 96;
  s.height = 72;
  std::vector<Light> lights;
  for (int i = 0; i < 16; ++i) {
    Light l;
    l.position = glm::vec3(std::cos(i * 0.7f) * 2.0f, std::sin(i * 1.3f) * 2.0f, 1.5f + 0.1f * float(i));
    l.intensity = 2.0f;
    lights.push_back(l);
  }
  s.lights = lights;
  RenderStats stats;
  const RenderOutput f = render(scene, s, stats);
  s.lighting.precision = ShadingPrecision::Double;
  const RenderOutput d = render(scene, s, stats);
  size_t lit = 0;
  double worst = 0.0;
  for (int c = 0; c < 3; ++c)
    for (size_t i = 0; i < f.beauty.rgba[size_t(c)].size(); ++i) {
      const double a = f.beauty.rgba[size_t(c)][i], b = d.beauty.rgba[size_t(c)][i];
      if (b < 1e-3) continue;
      worst = std::max(worst, std::abs(a - b) / b);
      ++lit;
    }
  EXPECT_GT(lit, 3000u);
  EXPECT_LT(worst, 1e-4);
  EXPECT_GT(worst, 0.0) << "identical bits: the double path did not run";
}

} // namespace
} // namespace dsr
