// Multi-sample rendering: the sample patterns, the pixel filters, and convergence of an
// edge-heavy image towards a many-sample reference.
#include <cmath>
#include <map>
#include <numbers>
#include <set>

#include "dsr/error.hpp"
#include "dsr/render.hpp"
#include "dsr/sampling.hpp"
#include "test_util.hpp"

namespace dsr {
namespace {

TEST(Sampling, Direct3DPatternsAndStratifiedGrids) {
  // D3D11 4x pattern, 1/16 pixel from the centre: (-2,-6) (6,-2) (-6,2) (2,6).
  const std::vector<SamplePosition> four = sample_pattern(4);
  ASSERT_EQ(four.size(), 4u);
  EXPECT_EQ(four[0].x, 128 - 32);
  EXPECT_EQ(four[0].y, 128 - 96);
  EXPECT_EQ(four[3].x, 128 + 32);
  EXPECT_EQ(four[3].y, 128 + 96);
  for (int spp : {1, 2, 4, 8, 16, 64, 256, 1024}) {
    const std::vector<SamplePosition> p = sample_pattern(spp);
    ASSERT_EQ(p.size(), size_t(spp));
    std::set<std::pair<int, int>> distinct;
    for (const SamplePosition &s : p) {
      EXPECT_TRUE(s.x >= 0 && s.x < 256 && s.y >= 0 && s.y < 256) << spp;
      distinct.insert({s.x, s.y});
    }
    EXPECT_EQ(distinct.size(), size_t(spp)) << spp;
    if (spp >= 64) { // one sample per cell of the grid
      const int side = int(std::lround(std::sqrt(double(spp)))), cell = 256 / side;
      std::set<int> cells;
      for (const SamplePosition &s : p)
        cells.insert((s.y / cell) * side + s.x / cell);
      EXPECT_EQ(cells.size(), size_t(spp));
    }
  }
  EXPECT_EQ(sample_pattern(1)[0].x, 128);
  EXPECT_THROW(sample_pattern(3), Error);
  EXPECT_THROW(sample_pattern(32), Error);
}

// Every entry of Direct3D 11's standard multisample patterns (D3D11_STANDARD_MULTISAMPLE_PATTERN,
// in 1/16 pixel from the pixel centre, y down), copied from the specification's tables.
TEST(Sampling, EveryEntryOfTheDirect3D11StandardPatterns) {
  const std::map<int, std::vector<std::pair<int, int>>> d3d11 = {
      {2, {{4, 4}, {-4, -4}}},
      {4, {{-2, -6}, {6, -2}, {-6, 2}, {2, 6}}},
      {8, {{1, -3}, {-1, 3}, {5, 1}, {-3, -5}, {-5, 5}, {-7, -1}, {3, 7}, {7, -7}}},
      {16,
       {{1, 1},
        {-1, -3},
        {-3, 2},
        {4, -1},
        {-5, -2},
        {2, 5},
        {5, 3},
        {3, -5},
        {-2, 6},
        {0, -7},
        {-4, -6},
        {-6, 4},
        {-8, 0},
        {7, -4},
        {6, 7},
        {-7, -8}}}};
  for (const auto &[spp, table] : d3d11) {
    const std::vector<SamplePosition> p = sample_pattern(spp);
    ASSERT_EQ(p.size(), table.size());
    for (size_t i = 0; i < table.size(); ++i) {
      EXPECT_EQ(p[i].x, 128 + 16 * table[i].first) << spp << "x, sample " << i;
      EXPECT_EQ(p[i].y, 128 + 16 * table[i].second) << spp << "x, sample " << i;
    }
  }
}

// The filters' values against their closed forms: pbrt-v4's Gaussian (sigma 0.5 px, radius 1.5,
// minus its value at the radius) and the 4-term Blackman-Harris window of radius 2.
TEST(Sampling, FilterValuesMatchTheirClosedForms) {
  const auto gaussian = [](double d) { return std::exp(-d * d / (2 * 0.25)) / std::sqrt(2 * std::numbers::pi * 0.25); };
  const auto blackman_harris = [](double d) {
    const double t = 2 * std::numbers::pi * (d + 2.0) / 4.0;
    return 0.35875 - 0.48829 * std::cos(t) + 0.14128 * std::cos(2 * t) - 0.01168 * std::cos(3 * t);
  };
  for (double d = 0.0; d < 1.5; d += 0.125)
    EXPECT_NEAR(filter_weight(PixelFilter::Gaussian, float(d)), gaussian(d) - gaussian(1.5), 2e-6) << d;
  for (double d = 0.0; d < 2.0; d += 0.125)
    EXPECT_NEAR(filter_weight(PixelFilter::BlackmanHarris, float(d)), blackman_harris(d), 2e-6) << d;
  // The ratio of the Gaussian's weights a pixel apart fixes sigma whatever the normalization.
  EXPECT_NEAR(filter_weight(PixelFilter::Gaussian, 1.0f) / filter_weight(PixelFilter::Gaussian, 0.0f),
              (gaussian(1.0) - gaussian(1.5)) / (gaussian(0.0) - gaussian(1.5)), 1e-5);
  EXPECT_EQ(filter_radius(PixelFilter::Box), 0.5f);
  EXPECT_EQ(filter_radius(PixelFilter::Gaussian), 1.5f);
  EXPECT_EQ(filter_radius(PixelFilter::BlackmanHarris), 2.0f);
}

TEST(Sampling, FiltersAreSymmetricAndVanishAtTheirRadius) {
  // Box: the pixels' weights of any sample sum to exactly one (each sample belongs to one pixel).
  for (float o = 0.0f; o < 1.0f; o += 1.0f / 64.0f) {
    float sum = 0.0f;
    for (int j = -2; j <= 2; ++j)
      sum += filter_weight(PixelFilter::Box, float(j) + o - 0.5f);
    EXPECT_EQ(sum, 1.0f) << o;
  }
  for (PixelFilter f : {PixelFilter::Gaussian, PixelFilter::BlackmanHarris}) {
    const float r = filter_radius(f);
    EXPECT_GT(filter_weight(f, 0.0f), 0.0f);
    EXPECT_NEAR(filter_weight(f, r - 1e-4f), 0.0f, 1e-3f * filter_weight(f, 0.0f));
    EXPECT_EQ(filter_weight(f, r), 0.0f);
    EXPECT_EQ(filter_weight(f, -r - 0.1f), 0.0f);
    for (float d = 0.05f; d < r; d += 0.1f) {
      EXPECT_NEAR(filter_weight(f, d), filter_weight(f, -d), 1e-6f) << d;
      EXPECT_LT(filter_weight(f, d), filter_weight(f, d - 0.05f)) << d; // decreasing away from the centre
    }
  }
  // Blackman-Harris's closed form at its centre: a0 + a1 + a2 + a3.
  EXPECT_NEAR(filter_weight(PixelFilter::BlackmanHarris, 0.0f), 0.35875f + 0.48829f + 0.14128f + 0.01168f, 1e-6f);
}

// A star of thin emissive wedges on black: almost every pixel near its centre is an edge pixel.
Scene star(int wedges) {
  Scene s;
  Primitive p;
  p.positions.push_back({0.0f, 0.0f, 0.0f});
  for (int k = 0; k < wedges; ++k) {
    const double a0 = 2.0 * std::numbers::pi * k / wedges + 0.1, a1 = a0 + 0.6 * std::numbers::pi / wedges;
    p.positions.push_back({float(3.0 * std::cos(a0)), float(3.0 * std::sin(a0)), 0.0f});
    p.positions.push_back({float(3.0 * std::cos(a1)), float(3.0 * std::sin(a1)), 0.0f});
    p.indices.insert(p.indices.end(), {0u, uint32_t(2 * k + 1), uint32_t(2 * k + 2)});
  }
  p.normals.assign(p.positions.size(), glm::vec3(0, 0, 1));
  p.material = 0;
  for (const auto &v : p.positions)
    p.bounds.extend(v);
  Material m;
  m.base_color_factor = glm::vec4(0.0f, 0.0f, 0.0f, 1.0f);
  m.emissive_factor = glm::vec3(1.0f, 0.5f, 0.25f);
  s.materials.push_back(m);
  s.primitives.push_back(std::move(p));
  s.instances.push_back(make_instance(glm::mat4(1.0f), 0, -1, s.primitives[0].bounds));
  s.bounds = s.instances[0].world_bounds;
  return s;
}

test::LitSettings star_settings(int spp, PixelFilter filter = PixelFilter::Box) {
  test::LitSettings s = test::settings(64, 64);
  s.threads = 2;
  s.camera.eye = glm::vec3(0.0f, 0.0f, 8.0f);
  s.camera.target = glm::vec3(0.0f);
  s.lights = std::vector<Light>{};
  s.lights_mode = LightsMode::Replace;
  s.spp = spp;
  s.filter = filter;
  return s;
}

double rmse(const ShadedImage &a, const ShadedImage &b) {
  double sum = 0.0;
  for (size_t i = 0; i < a.rgba[0].size(); ++i) {
    const double d = double(a.rgba[0][i]) - double(b.rgba[0][i]);
    sum += d * d;
  }
  return std::sqrt(sum / double(a.rgba[0].size()));
}

TEST(Sampling, AntiAliasingConvergesToTheReference) {
  const Scene scene = star(24);
  RenderStats stats;
  const ShadedImage reference = render(scene, star_settings(1024), stats).beauty;
  std::vector<double> errors;
  for (int spp : {1, 4, 16, 64, 256}) {
    errors.push_back(rmse(render(scene, star_settings(spp), stats).beauty, reference));
    RecordProperty("rmse_spp" + std::to_string(spp), std::to_string(errors.back()));
  }
  for (size_t i = 1; i < errors.size(); ++i)
    EXPECT_LT(errors[i], 0.7 * errors[i - 1]) << "spp step " << i;
  // Stratified sampling of edges: error ~ spp^-0.75 (pure random sampling would be ~spp^-0.5).
  const double slope = std::log(errors[0] / errors[4]) / std::log(256.0);
  EXPECT_GT(slope, 0.6) << "errors from 1 to 256 spp: " << errors[0] << " ... " << errors[4];
}

TEST(Sampling, FilteredCoverageOfAFullyCoveredRegionIsExact) {
  // Far from the star's edges, every sample of the wedges' interior sees the same radiance, so any
  // normalized filter returns it exactly, and the alpha (coverage) is 1.
  Scene scene = star(24);
  auto &p = scene.primitives[0];
  p.positions = {{-50, -50, 0}, {50, -50, 0}, {50, 50, 0}, {-50, 50, 0}};
  p.indices = {0, 1, 2, 0, 2, 3};
  p.normals.assign(4, glm::vec3(0, 0, 1));
  for (PixelFilter f : {PixelFilter::Box, PixelFilter::Gaussian, PixelFilter::BlackmanHarris}) {
    RenderStats stats;
    const ShadedImage img = render(scene, star_settings(16, f), stats).beauty;
    for (size_t i = 0; i < img.rgba[0].size(); ++i) {
      ASSERT_NEAR(img.rgba[0][i], 1.0f, 1e-6f);
      ASSERT_NEAR(img.rgba[3][i], 1.0f, 1e-6f);
    }
  }
}

TEST(Sampling, MultiSampleRendersAreTheSameForAnyThreadCount) {
  const Scene scene = star(24);
  test::LitSettings one = star_settings(16, PixelFilter::Gaussian), three = one;
  one.threads = 1;
  three.threads = 3;
  RenderStats stats;
  const RenderOutput a = render(scene, one, stats), b = render(scene, three, stats);
  for (int c = 0; c < 4; ++c)
    EXPECT_EQ(a.beauty.rgba[size_t(c)], b.beauty.rgba[size_t(c)]);
  EXPECT_EQ(a.gbuffer.id[1], b.gbuffer.id[1]);
}

TEST(Sampling, TheGBufferIsTheFirstSamples) {
  const Scene scene = star(24);
  test::LitSettings multi = star_settings(4);
  multi.aovs = {Layer::Id};
  const test::LitSettings one = star_settings(1);
  RenderStats stats;
  const RenderOutput out = render(scene, multi, stats);
  GBuffer first;
  GeometryCounters counters;
  render_gbuffer(scene, out.camera, raster_params(one, sample_pattern(4)[0]), {Layer::Id}, first, counters);
  EXPECT_EQ(out.gbuffer.id[1], first.id[1]);
  EXPECT_NE(render(scene, multi, stats).gbuffer.id[1], render(scene, star_settings(1), stats).gbuffer.id[1]);
}

} // namespace
} // namespace dsr
