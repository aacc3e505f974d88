// The shading terms of include/dsr/shading.hpp: against independent closed forms in long double on
// a dense grid, and against properties that do not depend on dsr's formulas (normalization of D,
// white furnace, reciprocity, Fresnel limits, no NaN or infinity).
#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include <gtest/gtest.h>

#include "dsr/shading.hpp"
#include "scene_gen/lcg.hpp"

namespace dsr {
namespace {

using LD = long double;
constexpr LD kPiL = std::numbers::pi_v<LD>;

// The specification's formulas written the textbook way, in long double.
LD reference_D(LD NoH, LD alpha) {
  if (alpha == 0) return 0; // the documented rule: a delta lobe, which no punctual light hits
  const LD a2 = alpha * alpha, t = NoH * NoH * (a2 - 1) + 1;
  return a2 / (kPiL * t * t);
}
LD reference_Vis(LD NoV, LD NoL, LD alpha) {
  const LD a2 = alpha * alpha;
  return 0.5L / (NoL * std::sqrt(NoV * NoV * (1 - a2) + a2) + NoV * std::sqrt(NoL * NoL * (1 - a2) + a2));
}
LD reference_F(LD f0, LD VoH) { return f0 + (1 - f0) * std::pow(1 - VoH, 5.0L); }

const std::vector<double> kRoughness = {0.0, 0.045, 0.1, 0.25, 0.5, 0.75, 0.9, 1.0};
const std::vector<double> kCosines = {0.0, 1e-4, 0.01, 0.1, 0.3, 0.5, 0.7, 0.9, 0.99, 0.999999, 1.0};

template <typename T> void expect_rel(T value, LD reference, double tolerance, const char *what) {
  const LD scale = std::max(std::abs(reference), LD(1e-30));
  EXPECT_LE(std::abs(LD(value) - reference) / scale, tolerance) << what << ": " << value << " vs " << double(reference);
}

template <typename T> void check_terms_on_grid(double tolerance) {
  for (double roughness : kRoughness) {
    const T alpha = alpha_from_roughness(T(roughness));
    const LD alpha_l = LD(alpha);
    for (double c : kCosines) {
      // D with the vector form: N = +Z, H at angle acos(c) from it.
      const T s = T(std::sqrt(std::max(0.0, 1.0 - c * c)));
      const Vec3<T> n(0, 0, 1), h(s, 0, T(c));
      const LD NoH = LD(h.z) / std::sqrt(LD(h.x) * h.x + LD(h.z) * h.z);
      expect_rel(D_GGX(n, h, alpha), reference_D(NoH, alpha_l), tolerance, "D");
      for (double c2 : kCosines) {
        if (c2 <= 0.0) continue; // Vis is evaluated only for NoL > 0
        const T NoV = std::max(T(c), kMinNoV<T>);
        expect_rel(V_SmithGGXCorrelated(NoV, T(c2), alpha), reference_Vis(LD(NoV), LD(c2), alpha_l), tolerance, "Vis");
      }
      for (double f0 : {0.0, 0.04, 0.5, 1.0})
        expect_rel(F_Schlick(T(f0), T(1), T(c)), reference_F(LD(T(f0)), LD(T(c))), tolerance, "F");
    }
  }
  expect_rel(Fd_Lambert<T>(), 1 / kPiL, tolerance, "Fd");
}

TEST(ShadingTerms, FloatMatchesTheClosedFormsOnADenseGrid) { check_terms_on_grid<float>(2e-6); }
TEST(ShadingTerms, DoubleMatchesTheClosedFormsOnADenseGrid) { check_terms_on_grid<double>(1e-13); }

// The material mixes, composed by hand from the reference terms, for every grid combination.
template <typename T> void check_mixes(double tolerance) {
  for (double roughness : kRoughness)
    for (double metallic : {0.0, 0.5, 1.0})
      for (double base : {0.0, 0.5, 1.0})
        for (double theta_v : {0.0, 0.5, 1.2, 1.55})
          for (double theta_l : {0.1, 0.7, 1.5}) {
            const Vec3<T> n(0, 0, 1);
            const Vec3<T> v(T(std::sin(theta_v)), 0, T(std::cos(theta_v)));
            const Vec3<T> l(T(-std::sin(theta_l) * 0.6), T(std::sin(theta_l) * 0.8), T(std::cos(theta_l)));
            const BrdfAngles<T> a = brdf_angles(n, v, l);
            const T alpha = alpha_from_roughness(T(roughness));
            const LD d = reference_D(LD(a.NoH), LD(alpha)), vis = reference_Vis(LD(a.NoV), LD(a.NoL), LD(alpha));
            const LD x = std::pow(1 - LD(a.VoH), 5.0L), b = LD(T(base)), m = LD(metallic);
            const LD fd = 0.04L + 0.96L * x, fm = b + (1 - b) * x;
            const LD spec = (1 - m) * ((1 - fd) * b / kPiL + fd * d * vis) + m * fm * d * vis;
            const LD f0 = 0.04L * (1 - m) + b * m, f = f0 + (1 - f0) * x;
            const LD simple = (1 - f) * b * (1 - m) / kPiL + f * d * vis;
            const BrdfValue<T> s = brdf_specification(a, Vec3<T>(T(base)), T(metallic), alpha);
            const BrdfValue<T> p = brdf_simplified(a, Vec3<T>(T(base)), T(metallic), alpha);
            expect_rel(s.total().x, spec, tolerance, "specification mix");
            expect_rel(p.total().x, simple, tolerance, "simplified mix");
            if (metallic != 0.5) expect_rel(p.total().x, LD(s.total().x), tolerance, "mixes agree at metallic 0, 1");
          }
}

TEST(ShadingTerms, MaterialMixesMatchTheirDefinitions) {
  check_mixes<float>(2e-5);
  check_mixes<double>(1e-12);
}

// ∫ D(h) (n·h) dω = 1, integrated numerically with θ = atan(α tan φ), φ uniform, which spreads
// the peak of any α over the whole range (the Jacobian is computed, not D's integral).
TEST(ShadingProperties, GgxIsNormalized) {
  for (double alpha : {0.002, 0.05, 0.2, 0.5, 1.0}) {
    const int steps = 200000;
    double sum = 0.0;
    for (int i = 0; i < steps; ++i) {
      const double phi = (i + 0.5) / steps * (kPiL / 2);
      const double theta = std::atan(alpha * std::tan(phi));
      const double dtheta_dphi =
          alpha / (std::cos(phi) * std::cos(phi) * (1 + alpha * alpha * std::tan(phi) * std::tan(phi)));
      const Vec3<double> n(0, 0, 1), h(std::sin(theta), 0, std::cos(theta));
      sum += D_GGX(n, h, alpha) * std::cos(theta) * std::sin(theta) * 2 * kPiL * dtheta_dphi;
    }
    EXPECT_NEAR(sum * (kPiL / 2) / steps, 1.0, 1e-6) << "alpha " << alpha;
  }
}

// Directional albedo ∫ f(l, v) NoL dω_l (white furnace), base color 1, split into its halves:
// the specular half by sampling half vectors from D (estimator f_spec / D * 4 VoH NoL / NoH, so D
// itself cancels), the diffuse half by cosine-weighted sampling (estimator f_diffuse * pi).
struct Albedo {
  double diffuse = 0.0, specular = 0.0;
  double total() const { return diffuse + specular; }
};

Albedo directional_albedo(double roughness, double theta_v, double metallic) {
  const double alpha = alpha_from_roughness(roughness);
  const Vec3<double> n(0, 0, 1), v(std::sin(theta_v), 0, std::cos(theta_v)), white(1.0);
  const int grid = 192;
  Albedo sum;
  for (int i = 0; i < grid; ++i)
    for (int j = 0; j < grid; ++j) {
      const double u1 = (i + 0.5) / grid, u2 = (j + 0.5) / grid, phi = 2 * kPiL * u2;
      // GGX half vector: tan^2 θ_h = α^2 u1 / (1 - u1).
      const double th = std::atan(alpha * std::sqrt(u1 / (1 - u1)));
      const Vec3<double> h(std::sin(th) * std::cos(phi), std::sin(th) * std::sin(phi), std::cos(th));
      const Vec3<double> l = 2 * glm::dot(v, h) * h - v;
      if (l.z > 0 && glm::dot(v, h) > 0) {
        const BrdfAngles<double> a = brdf_angles(n, v, l);
        const BrdfValue<double> f = brdf_specification(a, white, metallic, alpha);
        sum.specular += f.specular.x / D_GGX(a.NoH, a.NxH_squared, alpha) * 4 * a.VoH * a.NoL / a.NoH;
      }
      const double r = std::sqrt(u1);
      const Vec3<double> lc(r * std::cos(phi), r * std::sin(phi), std::sqrt(1 - u1));
      sum.diffuse += brdf_specification(brdf_angles(n, v, lc), white, metallic, alpha).diffuse.x * kPiL;
    }
  return {sum.diffuse / (grid * grid), sum.specular / (grid * grid)};
}

constexpr double kQuadratureSlack = 2e-3; // 192 x 192 stratified samples

TEST(ShadingProperties, WhiteFurnaceMetalNeverExceedsOne) {
  // F = 1 (metal, base color 1): what is left is D Vis, which single scattering can only lose.
  // Roughness 0 is a delta lobe that half-vector sampling cannot integrate (D = 0 everywhere it
  // is evaluated); 0.045 is the narrowest lobe tested, a near mirror.
  for (double roughness : {0.045, 0.1, 0.3, 0.5, 0.8, 1.0})
    for (double theta_v : {0.0, 0.4, 0.8, 1.2, 1.5}) {
      const Albedo a = directional_albedo(roughness, theta_v, 1.0);
      EXPECT_LE(a.total(), 1.0 + kQuadratureSlack) << "roughness " << roughness << " theta " << theta_v;
      EXPECT_GT(a.total(), 0.3) << "roughness " << roughness << " theta " << theta_v;
      if (roughness == 0.045) {
        EXPECT_NEAR(a.total(), 1.0, 0.01) << theta_v; // a mirror loses (almost) nothing
      }
    }
}

TEST(ShadingProperties, WhiteFurnaceDielectricHalvesNeverExceedOne) {
  // The specification's dielectric weights the diffuse by 1 - F(VoH) per light direction, not by
  // the specular lobe's albedo, so diffuse + specular exceeds 1 at grazing view angles (measured:
  // 1.09 at 1.2 rad, 1.64 at 1.5 rad for roughness 0.045). dsr follows the specification; each
  // half stays within 1, and the sum does up to 0.8 rad from the normal. (Roughness 0: see above.)
  for (double roughness : {0.045, 0.1, 0.3, 0.5, 0.8, 1.0})
    for (double theta_v : {0.0, 0.4, 0.8, 1.2, 1.5}) {
      const Albedo a = directional_albedo(roughness, theta_v, 0.0);
      EXPECT_LE(a.diffuse, 1.0 + kQuadratureSlack) << "roughness " << roughness << " theta " << theta_v;
      EXPECT_LE(a.specular, 1.0 + kQuadratureSlack) << "roughness " << roughness << " theta " << theta_v;
      if (theta_v <= 0.8) {
        EXPECT_LE(a.total(), 1.0 + kQuadratureSlack) << roughness << " " << theta_v;
      }
    }
  EXPECT_GT(directional_albedo(0.045, 1.5, 0.0).total(), 1.5); // the specification's known excess
}

TEST(ShadingProperties, BrdfIsReciprocal) {
  gen::Lcg lcg{7};
  auto rnd = [&] { return double(lcg.uniform()); };
  auto direction = [&] {
    const double z = 0.05 + 0.95 * rnd(), phi = 2 * kPiL * rnd(), r = std::sqrt(1 - z * z);
    return Vec3<double>(r * std::cos(phi), r * std::sin(phi), z);
  };
  const Vec3<double> n(0, 0, 1);
  for (int i = 0; i < 2000; ++i) {
    const Vec3<double> v = direction(), l = direction(), base(rnd(), rnd(), rnd());
    const double alpha = alpha_from_roughness(rnd()), metallic = rnd();
    for (auto brdf : {&brdf_specification<double>, &brdf_simplified<double>}) {
      const Vec3<double> a = brdf(brdf_angles(n, v, l), base, metallic, alpha).total();
      const Vec3<double> b = brdf(brdf_angles(n, l, v), base, metallic, alpha).total();
      for (int c = 0; c < 3; ++c)
        ASSERT_NEAR(a[c], b[c], 1e-12 * std::max(1.0, std::abs(a[c]))) << i;
    }
  }
}

TEST(ShadingProperties, FresnelAtNormalAndGrazingIncidence) {
  for (float f0 : {0.0f, 0.04f, 0.5f, 1.0f}) {
    EXPECT_FLOAT_EQ(F_Schlick(f0, 1.0f, 1.0f), f0);
    EXPECT_FLOAT_EQ(F_Schlick(f0, 1.0f, 0.0f), 1.0f);
  }
  const Vec3<float> gold(1.0f, 0.766f, 0.336f);
  EXPECT_EQ(F_Schlick(gold, Vec3<float>(1.0f), 1.0f), gold);
  EXPECT_EQ(F_Schlick(gold, Vec3<float>(1.0f), 0.0f), Vec3<float>(1.0f));
}

TEST(ShadingProperties, LightTermsFollowKhrLightsPunctual) {
  EXPECT_DOUBLE_EQ(range_window(0.0, 10.0), 1.0);
  EXPECT_DOUBLE_EQ(range_window(10.0, 10.0), 0.0);
  EXPECT_DOUBLE_EQ(range_window(20.0, 10.0), 0.0);
  EXPECT_DOUBLE_EQ(range_window(5.0, 10.0), 1.0 - 0.0625); // not squared (Filament squares it)
  EXPECT_DOUBLE_EQ(range_window(1e9, 0.0), 1.0);           // no range
  EXPECT_DOUBLE_EQ(inverse_square(4.0), 0.25);
  EXPECT_DOUBLE_EQ(inverse_square(0.0), 1e8);
  const Vec3<double> down(0, 0, -1);
  const double ci = std::cos(0.2), co = std::cos(0.4);
  EXPECT_DOUBLE_EQ(spot_factor(down, Vec3<double>(0, 0, 1), ci, co), 1.0); // on the axis
  const double at = 0.3; // halfway in angle: t = (cos 0.3 - cos 0.4) / (cos 0.2 - cos 0.4)
  const Vec3<double> to_light(-std::sin(at), 0, std::cos(at));
  const double t = (std::cos(at) - co) / (ci - co);
  EXPECT_NEAR(spot_factor(down, to_light, ci, co), t * t, 1e-15);
  EXPECT_DOUBLE_EQ(spot_factor(down, Vec3<double>(-std::sin(0.5), 0, std::cos(0.5)), ci, co), 0.0);
}

TEST(ShadingProperties, LambertianPlaneUnderAPointLight) {
  // Radiance = albedo / pi * NoL * I / d^2 for a rough dielectric, diffuse half only.
  SurfaceSample<double> s;
  s.base_color = Vec3<double>(0.5);
  s.perceptual_roughness = 1.0;
  PunctualLight<double> light;
  light.position = Vec3<double>(1, 0, 2);
  light.intensity = 10.0;
  const LightContribution<double> c = evaluate_light(s, light, MaterialMix::Specification);
  ASSERT_TRUE(c.reached);
  const double d2 = 5.0, nol = 2.0 / std::sqrt(5.0);
  const Vec3<double> l = glm::normalize(light.position), h = glm::normalize(l + s.to_eye);
  const double fd = 0.04 + 0.96 * std::pow(1 - glm::dot(s.to_eye, h), 5.0);
  EXPECT_NEAR(c.radiance.diffuse.x, (1 - fd) * 0.5 / kPiL * nol * 10.0 / d2, 1e-15);
}

TEST(ShadingProperties, RoughnessFloorIsAClampAndZeroIsAMirror) {
  // No floor by default (glTF 2.0): alpha = r^2 for any r in [0, 1]; a floor clamps below it.
  EXPECT_EQ(alpha_from_roughness(0.01), 0.0001);
  EXPECT_EQ(alpha_from_roughness(0.0), 0.0);
  EXPECT_EQ(alpha_from_roughness(0.01, 0.045), 0.045 * 0.045);
  EXPECT_EQ(alpha_from_roughness(0.5, 0.045), 0.25);
  EXPECT_EQ(alpha_from_roughness(1.5, 0.045), 1.0);
  // A light exactly in the mirror direction of a roughness-0 surface (H = N, where D is 0 / 0):
  // no specular (D = 0), no NaN; with the 0.045 floor, the value of roughness 0.045.
  SurfaceSample<double> s;
  s.base_color = Vec3<double>(0.8);
  s.metallic = 1.0;
  s.perceptual_roughness = 0.0;
  s.to_eye = glm::normalize(Vec3<double>(1, 0, 1));
  PunctualLight<double> light;
  light.position = Vec3<double>(-2, 0, 2);
  const LightContribution<double> mirror = evaluate_light(s, light, MaterialMix::Specification);
  EXPECT_TRUE(mirror.reached);
  EXPECT_FALSE(mirror.nonfinite);
  EXPECT_EQ(mirror.radiance.specular, Vec3<double>(0.0));
  const LightContribution<double> floored = evaluate_light(s, light, MaterialMix::Specification, 0.045);
  SurfaceSample<double> rough = s;
  rough.perceptual_roughness = 0.045;
  const LightContribution<double> at_floor = evaluate_light(rough, light, MaterialMix::Specification);
  EXPECT_GT(floored.radiance.specular.x, 10.0); // a sharp highlight
  EXPECT_EQ(floored.radiance.specular, at_floor.radiance.specular);
}

// docs/design.md §5's numerical rules as literal values, seen through the functions: a grazing
// or back-facing view gives NoV = 1e-4, a light at the sample gives 1 / 1e-8, and F0 = 0.04.
TEST(ShadingProperties, NumericalClampsAreTheDocumentedValues) {
  const Vec3<double> n(0, 0, 1), l(0, 0, 1);
  EXPECT_EQ(brdf_angles(n, glm::normalize(Vec3<double>(1, 0, 1e-7)), l).NoV, 1e-4);
  EXPECT_EQ(brdf_angles(n, glm::normalize(Vec3<double>(1, 0, -0.5)), l).NoV, 1e-4);
  EXPECT_EQ(brdf_angles(n, glm::normalize(Vec3<double>(1, 0, 1e-3)), l).NoV,
            glm::normalize(Vec3<double>(1, 0, 1e-3)).z);
  EXPECT_EQ(inverse_square(0.0), 1e8);
  EXPECT_EQ(inverse_square(1e-9f), 1e8f);
  EXPECT_EQ(inverse_square(4.0), 0.25);
  EXPECT_EQ(F_Schlick(kDielectricF0<double>, 1.0, 1.0), 0.04); // normal incidence
}

TEST(ShadingProperties, NoNanOrInfinityForFiniteInput) {
  const std::vector<Vec3<float>> vectors = {
      {0, 0, 0}, {0, 0, 1}, {0, 0, -1}, {1e-30f, 0, 0}, {1e30f, 1e30f, 1e30f}, {0.6f, 0.8f, 0}};
  int evaluations = 0;
  for (const auto &n : vectors)
    for (const auto &v : vectors)
      for (const auto &p : vectors)
        for (float roughness : {0.0f, 1.0f})
          for (float intensity : {0.0f, 1.0f, 1e30f})
            for (PunctualType type : {PunctualType::Point, PunctualType::Spot, PunctualType::Directional}) {
              SurfaceSample<float> s;
              s.normal = n;
              s.to_eye = v;
              s.perceptual_roughness = roughness;
              PunctualLight<float> light;
              light.type = type;
              light.position = p;
              light.direction = glm::length(p) > 0 ? p / glm::length(p) : Vec3<float>(0, 0, -1);
              light.intensity = intensity;
              light.range = 5.0f;
              for (MaterialMix mix : {MaterialMix::Specification, MaterialMix::Simplified}) {
                const LightContribution<float> c = evaluate_light(s, light, mix);
                for (int k = 0; k < 3; ++k) {
                  ASSERT_TRUE(std::isfinite(c.radiance.diffuse[k]));
                  ASSERT_TRUE(std::isfinite(c.radiance.specular[k]));
                }
                ++evaluations;
              }
            }
  EXPECT_GT(evaluations, 3000);
  // Degenerate single terms stay finite too.
  EXPECT_TRUE(std::isfinite(D_GGX(1.0f, 0.0f, alpha_from_roughness(0.0f))));
  EXPECT_TRUE(std::isfinite(V_SmithGGXCorrelated(kMinNoV<float>, 0.0f, alpha_from_roughness(0.0f))));
  EXPECT_EQ(V_SmithGGXCorrelated(0.0f, 0.0f, 0.0f), 0.0f);
}

} // namespace
} // namespace dsr
