// The depth-only pass (render_depth): the geometry pass's depth buffer without the G-buffer, in
// the depth formats a shadow map uses (docs/design.md §3).
#include <cmath>
#include <cstring>

#include "dsr/load_gltf.hpp"
#include "test_util.hpp"

namespace dsr {
namespace {

using test::make_scene;
using test::settings;
using test::window_camera;

TEST(DepthPass, Float32IsTheGeometryPassDepthBuffer) {
  // A real scene with alpha MASK (AlphaBlendModeTest), both depth directions.
  const Scene scene = load_gltf(test::scene_file("AlphaBlendModeTest"));
  for (bool reversed : {false, true}) {
    CameraRequest request;
    request.reversed_z = reversed;
    const Camera camera = make_camera(scene, request, 96, 54);
    const RasterParams params = raster_params(settings(96, 54, 8));
    GBuffer gb;
    GeometryCounters gc, dc;
    render_gbuffer(scene, camera, params, {Layer::Z}, gb, gc);
    Plane<float> depth;
    render_depth(scene, camera, params, DepthFormat::Float32, depth, dc);
    ASSERT_EQ(depth.size(), gb.depth.size());
    EXPECT_EQ(0, std::memcmp(depth.data(), gb.depth.data(), depth.size() * sizeof(float))) << reversed;
    EXPECT_EQ(dc.pixels_covered, gc.pixels_covered);
    EXPECT_EQ(dc.samples_alpha_discarded, gc.samples_alpha_discarded);
    EXPECT_GT(dc.samples_alpha_discarded, 0u); // the mask was tested
  }
}

// Two triangles over the top-left corner, window depths 1e-6 apart, the nearer one submitted
// second and alpha MASK with alpha 0 (discarded wherever its alpha is tested). In float32 the
// second passes the depth test and is discarded; in 16 bits both store the same value, so LESS
// rejects the second before its alpha is tested; in 24 bits they differ again.
Scene two_layers(float z_first, float z_second) {
  Scene s = make_scene({{-10, -10, z_first}, {-10, 12, z_first}, {12, -10, z_first}}, {0, 1, 2}, true);
  Primitive second = s.primitives[0];
  for (glm::vec3 &p : second.positions)
    p.z = z_second;
  second.material = 1;
  s.primitives.push_back(second);
  Material mask = s.materials[0];
  mask.alpha_mode = AlphaMode::Mask;
  mask.base_color_factor.a = 0.0f;
  s.materials.push_back(mask);
  s.instances.push_back(make_instance(glm::mat4(1.0f), 1, -1, second.bounds));
  return s;
}

TEST(DepthPass, UnormFormatsQuantizeBeforeTheDepthTest) {
  constexpr int W = 8, H = 8;
  const float z_first = 0.25f, z_second = 0.25f - 1e-6f;
  const Scene scene = two_layers(z_first, z_second);
  const RasterParams params = raster_params(settings(W, H, 4));
  const auto quantized = [](float z, double max) { return float(std::nearbyint(double(z) * max) / max); };
  Plane<float> d32, d16, d24;
  GeometryCounters c32, c16, c24;
  render_depth(scene, window_camera(W, H), params, DepthFormat::Float32, d32, c32);
  render_depth(scene, window_camera(W, H), params, DepthFormat::Unorm16, d16, c16);
  render_depth(scene, window_camera(W, H), params, DepthFormat::Unorm24, d24, c24);
  ASSERT_EQ(quantized(z_first, 65535.0), quantized(z_second, 65535.0));
  ASSERT_NE(quantized(z_first, 16777215.0), quantized(z_second, 16777215.0));
  EXPECT_EQ(d32[0], z_first); // the second was discarded everywhere
  EXPECT_EQ(d16[0], quantized(z_first, 65535.0));
  EXPECT_EQ(d24[0], quantized(z_first, 16777215.0));
  EXPECT_EQ(c32.samples_alpha_discarded, c32.pixels_covered);
  EXPECT_EQ(c16.samples_alpha_discarded, 0u);
  EXPECT_EQ(c24.samples_alpha_discarded, c24.pixels_covered);
  EXPECT_GT(c16.pixels_covered, 0u);
  // The top-right pixel is outside both: the clear depth.
  EXPECT_EQ(d16[size_t(W - 1)], 1.0f);
}

} // namespace
} // namespace dsr
