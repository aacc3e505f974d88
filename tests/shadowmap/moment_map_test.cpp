// The moment filters' math against hand-computed values, and their maps' build: the storage
// format's rounding, the prefilter, the bounds' range.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <Imath/half.h>

#include "dsr/sampling.hpp"
#include "dsr/shadow_maps.hpp"
#include "shadowmap/moment_maps.hpp"

namespace dsr {
namespace {

// Half the texels at depth a, half at b: the mean of depth_moments() over them.
glm::vec4 two_depths(ShadowFilter f, float a, float b, glm::vec2 c = {40.0f, 5.0f},
                     MomentFormat format = MomentFormat::Float32) {
  return 0.5f * (depth_moments(f, a, c, format) + depth_moments(f, b, c, format));
}

TEST(MomentMap, ChebyshevBoundsTheLitFractionOfTwoDepths) {
  // a = 0.2, b = 0.6: mean 0.4, variance 0.04; at t = 0.8, 0.04 / (0.04 + 0.16) = 0.2.
  const glm::vec4 m = two_depths(ShadowFilter::Vsm, 0.2f, 0.6f);
  EXPECT_FLOAT_EQ(m.x, 0.4f);
  EXPECT_FLOAT_EQ(m.y, 0.2f);
  EXPECT_NEAR(chebyshev_upper_bound({m.x, m.y}, 0.8f, 0.0f, 0.0f), 0.2f, 1e-6f);
  EXPECT_EQ(chebyshev_upper_bound({m.x, m.y}, 0.4f, 0.0f, 0.0f), 1.0f);    // at the mean or in front: lit
  EXPECT_EQ(chebyshev_upper_bound({0.5f, 0.25f}, 0.5f, 0.0f, 0.0f), 1.0f); // its own surface, no variance floor
  // Light-bleeding reduction 0.1: (0.2 - 0.1) / 0.9.
  EXPECT_NEAR(chebyshev_upper_bound({m.x, m.y}, 0.8f, 0.0f, 0.1f), 0.1f / 0.9f, 1e-6f);
  // The variance floor replaces a smaller variance: one depth 0.4, floor 0.01, t = 0.5: 0.01 / 0.02.
  EXPECT_NEAR(chebyshev_upper_bound({0.4f, 0.16f}, 0.5f, 0.01f, 0.0f), 0.5f, 1e-5f);
}

TEST(MomentMap, EvsmWarpsDepthExponentially) {
  // z = 0.75: z' = 0.5, (e^(40 * 0.5), -e^(-5 * 0.5)).
  const glm::vec2 w = evsm_warp(0.75f, {40.0f, 5.0f});
  EXPECT_FLOAT_EQ(w.x, std::exp(20.0f));
  EXPECT_FLOAT_EQ(w.y, -std::exp(-2.5f));
  // Two depths 0.25 and 0.75 with exponent 2: warps e^-1 and e, mean cosh 1, mean square cosh 2,
  // variance sinh^2 1; a receiver at z = 1 (warp e^2): sinh^2 1 / (sinh^2 1 + (e^2 - cosh 1)^2).
  const glm::vec4 m = two_depths(ShadowFilter::Evsm2, 0.25f, 0.75f, {2.0f, 2.0f});
  EXPECT_NEAR(m.x, std::cosh(1.0), 1e-6);
  EXPECT_NEAR(m.y, std::cosh(2.0), 1e-6);
  const double v = std::sinh(1.0) * std::sinh(1.0), d = std::exp(2.0) - std::cosh(1.0);
  EXPECT_NEAR(chebyshev_upper_bound({m.x, m.y}, evsm_warp(1.0f, {2.0f, 2.0f}).x, 0.0f, 0.0f), v / (v + d * d), 1e-6);
  // EVSM4's channels: the positive and negative warps, then their squares.
  const glm::vec4 four = depth_moments(ShadowFilter::Evsm4, 0.75f, {40.0f, 5.0f}, MomentFormat::Float32);
  EXPECT_EQ(four, glm::vec4(w.x, w.y, w.x * w.x, w.y * w.y));
}

TEST(MomentMap, EvsmExponentsDefaultAndLimitByFormat) {
  MomentSettings s;
  EXPECT_EQ(evsm_exponents(s), glm::vec2(40.0f, 5.0f));
  s.format = MomentFormat::Float16;
  EXPECT_EQ(evsm_exponents(s), glm::vec2(5.54f));
  EXPECT_EQ(evsm_exponent_limit(MomentFormat::Float32), 42.0f);
  EXPECT_EQ(evsm_exponent_limit(MomentFormat::Float16), 5.54f);
  // At the limit the squared warp of depth 1 fits the format; a little over, float16's does not.
  EXPECT_TRUE(std::isfinite(std::exp(2.0f * 42.0f)));
  EXPECT_TRUE(std::isfinite(float(Imath::half(std::exp(2.0f * 5.54f)))));
  EXPECT_FALSE(std::isfinite(float(Imath::half(std::exp(2.0f * 5.6f)))));
  s.evsm_exponents = glm::vec2(3.0f, 4.0f);
  EXPECT_EQ(evsm_exponents(s), glm::vec2(3.0f, 4.0f));
}

TEST(MomentMap, HamburgerMsmOfTwoDepthsCountsTheNearerOne) {
  // Two depths 0.3 and 0.7 with weights 1/4 and 3/4: the moments determine the distribution, so a
  // receiver between them is shadowed by the nearer's weight, one behind both by all of it.
  const glm::vec4 b = 0.25f * depth_moments(ShadowFilter::Msm, 0.3f, {}, MomentFormat::Float32) +
                      0.75f * depth_moments(ShadowFilter::Msm, 0.7f, {}, MomentFormat::Float32);
  EXPECT_NEAR(msm_hamburger_visibility(b, 0.5f, 0.0f, 3e-5f), 0.75f, 2e-3f);
  EXPECT_NEAR(msm_hamburger_visibility(b, 0.9f, 0.0f, 3e-5f), 0.0f, 2e-3f);
  EXPECT_EQ(msm_hamburger_visibility(b, 0.1f, 0.0f, 3e-5f), 1.0f);
  // The depth bias moves the receiver toward the light: at 0.75 - 0.1 it is between the two again.
  EXPECT_NEAR(msm_hamburger_visibility(b, 0.75f, 0.1f, 3e-5f), 0.75f, 2e-3f);
  // Float16's optimized quantization (Peters & Klein §4.3) is undone at the lookup: the same bound.
  const glm::vec4 q = 0.25f * depth_moments(ShadowFilter::Msm, 0.3f, {}, MomentFormat::Float16) +
                      0.75f * depth_moments(ShadowFilter::Msm, 0.7f, {}, MomentFormat::Float16);
  EXPECT_NE(q, b);
  ShadowMapSettings s;
  s.filter = ShadowFilter::Msm;
  s.moments.format = MomentFormat::Float16;
  EXPECT_NEAR(moment_visibility(s, q, 0.5f), 0.75f, 2e-3f);
}

TEST(MomentMap, GaussianWeightsSumToOneAndFallOffAsTheGaussian) {
  EXPECT_EQ(gaussian_weights(0.0f), std::vector<float>{1.0f});
  for (float sigma : {0.5f, 1.0f, 2.5f}) {
    const std::vector<float> w = gaussian_weights(sigma);
    const int radius = int(std::ceil(3.0f * sigma));
    ASSERT_EQ(w.size(), size_t(2 * radius + 1));
    double sum = 0.0;
    for (float v : w)
      sum += v;
    EXPECT_NEAR(sum, 1.0, 1e-6);
    for (int k = 0; k < radius; ++k) {
      EXPECT_EQ(w[size_t(radius + k)], w[size_t(radius - k)]);
      EXPECT_NEAR(w[size_t(radius + k + 1)] / w[size_t(radius + k)], std::exp(-(2 * k + 1) / (2.0 * sigma * sigma)),
                  1e-5);
    }
  }
}

// A size x size orthographic map whose left half is at depth a, right half at b.
ShadowMapView split_map(int size, float a, float b) {
  ShadowMapView view;
  view.camera.type = ProjectionType::Orthographic;
  view.size = size;
  view.depth.resize(size_t(size * size));
  for (int i = 0; i < size * size; ++i)
    view.depth[size_t(i)] = i % size < size / 2 ? a : b;
  return view;
}

TEST(MomentMap, TheMapIsPrefilteredAndStoredAsTheFormatRounds) {
  ShadowMapSettings s;
  s.filter = ShadowFilter::Vsm;
  s.moments.prefilter_sigma = 0.0f;
  ShadowMapView raw = split_map(16, 0.2f, 0.6f);
  build_moment_map(raw, s);
  ASSERT_EQ(raw.moments.size(), 2u);
  EXPECT_EQ(raw.moments[0][3], 0.2f);
  EXPECT_EQ(raw.moments[1][12], 0.6f * 0.6f);
  // Prefiltered: each texel the weighted sum across then down; rows are alike, so the column sums.
  s.moments.prefilter_sigma = 1.0f;
  ShadowMapView blurred = split_map(16, 0.2f, 0.6f);
  build_moment_map(blurred, s);
  const std::vector<float> w = gaussian_weights(1.0f);
  float expected = 0.0f;
  for (int k = -3; k <= 3; ++k)
    expected += w[size_t(k + 3)] * (7 + k < 8 ? 0.2f : 0.6f);
  EXPECT_NEAR(blurred.moments[0][16 * 5 + 7], expected, 1e-6f);
  EXPECT_FLOAT_EQ(blurred.moments[0][16 * 5 + 0], raw.moments[0][0]); // far from the step: unchanged
  // Float16: every stored value is a half, and they differ from float32's.
  s.moments.format = MomentFormat::Float16;
  ShadowMapView half = split_map(16, 0.2f, 0.6f);
  build_moment_map(half, s);
  size_t differ = 0;
  for (size_t c = 0; c < 2; ++c)
    for (size_t i = 0; i < 256; ++i) {
      EXPECT_EQ(half.moments[c][i], float(Imath::half(half.moments[c][i])));
      differ += half.moments[c][i] != blurred.moments[c][i];
    }
  EXPECT_GT(differ, 100u);
}

TEST(MomentMap, PerspectiveMapsHoldMomentsOfLinearDepth) {
  Camera light;
  light.znear = 0.1f;
  light.zfar = 100.0f;
  light.projection = perspective_d3d(1.0f, 1.0f, light.znear, light.zfar, false);
  for (float w : {0.1f, 1.0f, 50.0f, 100.0f}) {
    const glm::vec4 clip = light.projection * glm::vec4(0.0f, 0.0f, -w, 1.0f);
    EXPECT_NEAR(moment_depth(light, clip.z / clip.w), (w - 0.1f) / 99.9f, 1e-4f) << w;
  }
  light.type = ProjectionType::Orthographic;
  EXPECT_EQ(moment_depth(light, 0.37f), 0.37f);
}

TEST(MomentMap, EveryBoundIsWithinZeroAndOneAndFinite) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> depth(0.0f, 1.0f);
  for (ShadowFilter f : {ShadowFilter::Vsm, ShadowFilter::Evsm2, ShadowFilter::Evsm4, ShadowFilter::Msm})
    for (MomentFormat format : {MomentFormat::Float32, MomentFormat::Float16}) {
      ShadowMapSettings s;
      s.filter = f;
      s.moments.format = format;
      for (int trial = 0; trial < 2000; ++trial) {
        // Two texels of random depths (equal one time in four, at 0 or 1 now and then), a receiver.
        float a = depth(rng), b = trial % 4 == 0 ? a : depth(rng);
        if (trial % 50 == 1) a = 0.0f;
        if (trial % 50 == 2) b = 1.0f;
        ShadowMapView view = split_map(2, a, b);
        build_moment_map(view, s);
        // A bilinear sample between the two texels.
        const float t = depth(rng), z = trial % 7 == 0 ? a : depth(rng);
        glm::vec4 m(0.0f);
        for (size_t c = 0; c < view.moments.size(); ++c)
          m[int(c)] = (1.0f - t) * view.moments[c][0] + t * view.moments[c][1];
        const float v = moment_visibility(s, m, z);
        ASSERT_TRUE(v >= 0.0f && v <= 1.0f) << int(f) << " " << a << " " << b << " " << z << ": " << v;
      }
    }
}

} // namespace
} // namespace dsr
