// A GPU shader's GGX term ported to C++ and checked against dsr's reference (docs/library.md).
// What it shows: the usual form, NoH^2 (a^2 - 1) + 1, cancels in float near the highlight peak of
// smooth surfaces; written with |N x H|^2 for 1 - NoH^2, as dsr does, float agrees to 1e-6.
#include <cmath>

#include <dsr/shading.hpp>
#include <gtest/gtest.h>

// D as most shaders write it, with a = roughness^2.
float ggx_usual(float NoH, float roughness) {
  const float a = roughness * roughness;
  const float d = NoH * NoH * (a * a - 1.0f) + 1.0f;
  return a * a / (3.14159265f * d * d);
}

// The same D with 1 - NoH^2 taken from the vectors as |N x H|^2 (Lagrange's identity).
float ggx_rewritten(const glm::vec3 &n, const glm::vec3 &h, float roughness) {
  const float a = roughness * roughness;
  const glm::vec3 nxh = glm::cross(n, h);
  const float k = a / (glm::dot(nxh, nxh) + (glm::dot(n, h) * a) * (glm::dot(n, h) * a));
  return k * k / 3.14159265f;
}

// The largest relative error of a port against dsr::D_GGX evaluated in double from the same
// float vectors, over half vectors from the normal out to 90 degrees, densest near the peak.
template <typename Port> double worst_relative_error(float roughness, Port port) {
  double worst = 0.0;
  for (int i = 0; i <= 4096; ++i) {
    const double theta = 1.5707963 * std::pow(i / 4096.0, 3.0);
    const glm::vec3 n(0.0f, 0.0f, 1.0f), h(float(std::sin(theta)), 0.0f, float(std::cos(theta)));
    const double reference = dsr::D_GGX<double>(glm::dvec3(n), glm::dvec3(h), double(roughness) * roughness);
    worst = std::max(worst, std::abs(port(n, h) - reference) / reference);
  }
  return worst;
}

TEST(MyShader, RewrittenGgxMatchesTheReferenceAtEveryRoughness) {
  for (float roughness : {0.045f, 0.1f, 0.25f, 0.5f, 1.0f})
    EXPECT_LT(worst_relative_error(roughness, [&](auto n, auto h) { return ggx_rewritten(n, h, roughness); }), 1e-6)
        << "roughness " << roughness;
}

TEST(MyShader, UsualGgxNeedsALooserToleranceOnSmoothSurfaces) {
  const auto usual = [](float roughness) {
    return worst_relative_error(roughness, [&](auto n, auto h) { return ggx_usual(glm::dot(n, h), roughness); });
  };
  EXPECT_LT(usual(1.0f), 1e-6);
  EXPECT_LT(usual(0.25f), 1e-4);
  // At roughness 0.045 the usual form is 3 % off next to NoH = 1: the reference catches it.
  EXPECT_GT(usual(0.045f), 1e-2);
  EXPECT_LT(usual(0.045f), 5e-2);
}
