// The vectorized lighting loop against the scalar reference functions of shading.hpp, evaluated in
// double precision, on a synthetic G-buffer of random and degenerate samples; and the same image
// from every SIMD target the CPU supports.
#include <array>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <tuple>
#include <utility>
#include <vector>

#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <gtest/gtest.h>
#include <hwy/aligned_allocator.h>
#include <hwy/targets.h>

#include "dsr/lighting_pass.hpp"
#include "lighting/shade_kernel.hpp"
#include "test_util.hpp"

namespace dsr {
namespace {

constexpr int kW = 61, kH = 37; // not multiples of the tile or of any vector width

struct SyntheticFrame {
  Scene scene; // no materials: every sample uses the glTF default material (lit)
  Camera camera;
  GBuffer gbuffer;
  std::vector<Light> lights;
};

// Random unit vector.
glm::vec3 direction(std::mt19937 &rng) {
  std::normal_distribution<float> g;
  glm::vec3 v;
  do
    v = {g(rng), g(rng), g(rng)};
  while (glm::dot(v, v) < 1e-6f);
  return glm::normalize(v);
}

SyntheticFrame make_frame() {
  SyntheticFrame f;
  const glm::vec3 eye(0.3f, 0.2f, 4.0f);
  f.camera.world_to_camera = glm::lookAtRH(eye, glm::vec3(0.0f), glm::vec3(0, 1, 0));
  f.camera.projection = perspective_d3d(0.8f, float(kW) / float(kH), 0.1f, 100.0f, false);
  f.camera.znear = 0.1f;
  f.camera.zfar = 100.0f;
  const LayerSet layers = lighting_inputs({});
  f.gbuffer.allocate(kW, kH, layers, false);
  GBuffer &gb = f.gbuffer;
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  const float special[] = {0.0f, 1.0f, 0.5f};
  for (size_t i = 0; i < gb.pixel_count(); ++i) {
    const bool sky = i % 11 == 3;
    gb.id[1][i] = sky ? kNoHit : 0u;
    gb.id[2][i] = kDefaultMaterialId;
    const glm::vec3 p = glm::vec3(u(rng), u(rng), u(rng)) * 2.0f - 1.0f;
    glm::vec3 n = direction(rng);
    if (glm::dot(n, eye - p) < 0.0f && i % 3 != 0) n = -n; // mostly facing the eye; some not
    const float view_depth = -(f.camera.world_to_camera * glm::vec4(p, 1.0f)).z;
    gb.plane(Layer::Z, 0)[i] = sky ? clear_value(Layer::Z) : view_depth;
    for (int c = 0; c < 3; ++c) {
      gb.plane(Layer::P, c)[i] = p[c];
      gb.plane(Layer::N, c)[i] = n[c];
      gb.plane(Layer::Albedo, c)[i] = i % 7 < 3 ? special[i % 7] : u(rng);
      gb.plane(Layer::Emission, c)[i] = 0.0f;
    }
    gb.plane(Layer::Roughness, 0)[i] = i % 5 < 2 ? special[i % 5] : u(rng); // includes 0 and 1
    gb.plane(Layer::Metallic, 0)[i] = i % 13 < 3 ? special[i % 13] : u(rng);
  }
  for (int k = 0; k < 24; ++k) {
    Light l;
    l.type = k < 4 ? LightType::Directional : k < 14 ? LightType::Point : LightType::Spot;
    l.color = glm::vec3(u(rng), u(rng), u(rng));
    l.intensity = 0.5f + 4.0f * u(rng);
    l.position = glm::vec3(u(rng), u(rng), u(rng)) * 4.0f - 2.0f;
    l.direction = direction(rng);
    if (k % 2 == 0 && l.type != LightType::Directional) l.range = 1.0f + 2.0f * u(rng);
    l.inner_cone_angle = 0.3f * u(rng);
    l.outer_cone_angle = l.inner_cone_angle + 0.6f * u(rng);
    f.lights.push_back(l);
  }
  // Degenerate: a point light exactly at a sample (no direction), and a sample lit from straight
  // behind its view direction (l = -v: no half vector).
  Light at_sample;
  at_sample.position = {gb.plane(Layer::P, 0)[0], gb.plane(Layer::P, 1)[0], gb.plane(Layer::P, 2)[0]};
  f.lights.push_back(at_sample);
  Light behind;
  behind.type = LightType::Directional;
  behind.direction = glm::normalize(eye - at_sample.position);
  f.lights.push_back(behind);
  return f;
}

ShadedImage shade_brute_force(const SyntheticFrame &f, LightingSettings settings, LightingCounters &counters) {
  settings.tiled_culling = false;
  settings.split_layers = true;
  const LightGrid grid = cull_lights(f.gbuffer, f.camera, f.lights, settings);
  ShadedImage img;
  shade(f.scene, f.gbuffer, f.camera, f.lights, grid, nullptr, settings, img, counters);
  return img;
}

class ShadeKernel : public testing::TestWithParam<MaterialMix> {};

TEST_P(ShadeKernel, MatchesTheScalarFunctionsInDoublePrecision) {
  const SyntheticFrame f = make_frame();
  LightingSettings settings;
  settings.mix = GetParam();
  LightingCounters counters;
  const ShadedImage img = shade_brute_force(f, settings, counters);
  const GBuffer &gb = f.gbuffer;
  const glm::dvec3 eye = f.camera.eye();
  double max_relative = 0.0;
  int compared = 0;
  for (size_t i = 0; i < gb.pixel_count(); ++i) {
    if (!gb.covered(i)) {
      EXPECT_EQ(img.rgba[3][i], 0.0f);
      continue;
    }
    SurfaceSample<double> s;
    s.position = {gb.plane(Layer::P, 0)[i], gb.plane(Layer::P, 1)[i], gb.plane(Layer::P, 2)[i]};
    s.normal = {gb.plane(Layer::N, 0)[i], gb.plane(Layer::N, 1)[i], gb.plane(Layer::N, 2)[i]};
    s.to_eye = glm::normalize(eye - s.position);
    s.base_color = {gb.plane(Layer::Albedo, 0)[i], gb.plane(Layer::Albedo, 1)[i], gb.plane(Layer::Albedo, 2)[i]};
    s.metallic = gb.plane(Layer::Metallic, 0)[i];
    s.perceptual_roughness = gb.plane(Layer::Roughness, 0)[i];
    BrdfValue<double> sum;
    for (const Light &l : f.lights) {
      const LightContribution<double> c = evaluate_light(s, to_punctual<double>(l), settings.mix);
      sum.diffuse += c.radiance.diffuse;
      sum.specular += c.radiance.specular;
    }
    for (int c = 0; c < 3; ++c) {
      const double want[2] = {sum.diffuse[c], sum.specular[c]};
      const double got[2] = {img.diffuse[size_t(c)][i], img.specular[size_t(c)][i]};
      for (int half = 0; half < 2; ++half) {
        const double error = std::abs(got[half] - want[half]);
        // Float inputs, float arithmetic: a few ulps per term, more where GGX peaks at roughness
        // 0.045 and a rounding of the half vector moves the lobe.
        EXPECT_LE(error, 1e-4 * want[half] + 1e-9)
            << "pixel " << i << " channel " << c << (half ? " specular" : " diffuse") << ": " << got[half] << " vs "
            << want[half];
        if (want[half] > 1e-6) {
          max_relative = std::max(max_relative, error / want[half]);
          ++compared;
        }
      }
    }
  }
  EXPECT_GT(compared, 4000);
  EXPECT_EQ(counters.nonfinite_replaced, 0u);
  RecordProperty("max_relative_error", std::to_string(max_relative));
  RecordProperty("simd_target", shading_simd_target());
}

INSTANTIATE_TEST_SUITE_P(BothMixes, ShadeKernel, testing::Values(MaterialMix::Specification, MaterialMix::Simplified));

TEST(ShadeKernelNumerics, OverflowIsReplacedByZeroAndCounted) {
  SyntheticFrame f = make_frame();
  f.lights.resize(1);
  f.lights[0].type = LightType::Directional;
  f.lights[0].intensity = 3e38f; // finite, but radiance overflows float wherever the BRDF exceeds 1
  LightingCounters counters;
  const ShadedImage img = shade_brute_force(f, {}, counters);
  for (const auto &plane : img.rgba)
    for (float v : plane)
      ASSERT_TRUE(std::isfinite(v));
  EXPECT_GT(counters.nonfinite_replaced, 0u);
  EXPECT_LT(counters.nonfinite_replaced, counters.pixel_light_evaluations);
}

// Every lane does the same IEEE operations on every target, so AVX2 and AVX-512 machines write the
// same bytes. Runs each target this CPU supports (a CPU without AVX-512 checks AVX2 alone).
TEST(ShadeKernelNumerics, EverySimdTargetGivesTheSameBytes) {
  const SyntheticFrame f = make_frame();
  // The targets dispatch can choose: AVX2 (the build's x86-64-v3 baseline) and better; Highway's
  // scalar fallback is compiled but never chosen. On x86 a lower bit is a better target.
  std::vector<int64_t> targets;
  for (int64_t target : hwy::SupportedAndGeneratedTargets())
    if (target <= HWY_AVX2) targets.push_back(target);
  DSR_NEED_TWO_SIMD_TARGETS(targets.size(), shading_simd_target());
  std::vector<ShadedImage> images;
  std::vector<std::string> names;
  for (int64_t target : targets) {
    hwy::SetSupportedTargetsForTest(target);
    names.emplace_back(shading_simd_target());
    EXPECT_EQ(names.back(), hwy::TargetName(target));
    LightingCounters counters;
    images.push_back(shade_brute_force(f, {}, counters));
  }
  hwy::SetSupportedTargetsForTest(0);
  for (size_t k = 1; k < images.size(); ++k)
    for (int c = 0; c < 4; ++c)
      EXPECT_EQ(std::memcmp(images[k].rgba[size_t(c)].data(), images[0].rgba[size_t(c)].data(),
                            images[0].rgba[size_t(c)].size() * sizeof(float)),
                0)
          << names[k] << " and " << names[0] << " differ in channel " << c;
}

// The kernel's ray and view-vector helpers are the scalar functions of shading.hpp and GLM, bit for
// bit, on every SIMD target: random points (some within 1/32 of the origin, where the offset
// switches to a fixed step), normals and lights, against offset_ray_origin, glm::normalize,
// glm::length and glm::dot evaluated one sample at a time. The rays are made in packets laid out
// as Embree's RTCRay16 (fields of 16 lanes side by side), for a count that is not a multiple of
// 16, with lanes the light does not reach, some packets without any, and padding lanes marked
// reached: exactly the reached lanes are cast, and packets without any are not written.
TEST(ShadeKernelNumerics, RayHelpersEqualTheScalarFunctionsOnEveryTarget) {
  constexpr size_t kCount = 250, kPadded = 256, kPackets = kPadded / 16;
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  using Planes = std::array<hwy::AlignedFreeUniquePtr<float[]>, 3>;
  Planes position, ng, to_eye;
  for (Planes *planes : {&position, &ng, &to_eye})
    for (auto &plane : *planes)
      plane = hwy::AllocateAligned<float>(kPadded);
  auto reached = hwy::AllocateAligned<float>(kPadded);
  std::vector<glm::vec3> p(kPadded), n(kPadded);
  for (size_t i = 0; i < kPadded; ++i) {
    const float scale = i % 4 == 0 ? 0.03f : i % 4 == 1 ? 1.0f : 1000.0f;
    p[i] = glm::vec3(u(rng), u(rng), u(rng)) * scale;
    n[i] = direction(rng);
    for (int c = 0; c < 3; ++c) {
      position[size_t(c)][i] = p[i][c];
      ng[size_t(c)][i] = n[i][c];
    }
    reached[i] = (i / 16 == 2 || i / 16 == 9 || i % 5 == 0) ? 0.0f : 1.0f;
  }
  const auto ptrs = [](Planes &planes) {
    return std::array<float *, 3>{planes[0].get(), planes[1].get(), planes[2].get()};
  };
  // Packets of origin[3], tnear, direction[3], tfar and valid, 16 lanes each.
  constexpr size_t kStride = 9 * 16;
  const auto packets = [&](hwy::AlignedFreeUniquePtr<float[]> &storage) {
    storage = hwy::AllocateAligned<float>(kPackets * kStride);
    std::fill_n(storage.get(), kPackets * kStride, std::numeric_limits<float>::quiet_NaN());
    float *f = storage.get();
    return kernel::RayPackets{
        {f, f + 16, f + 32}, f + 48, {f + 64, f + 80, f + 96}, f + 112, reinterpret_cast<int32_t *>(f + 128), kStride};
  };
  const auto lane = [](size_t i) { return i / 16 * kStride + i % 16; };
  const glm::vec3 eye(0.3f, -2.0f, 5.0f);
  Light point;
  point.position = {0.01f, -3.5f, 120.0f};
  Light sun;
  sun.type = LightType::Directional;
  sun.direction = glm::normalize(glm::vec3(0.2f, -1.0f, 0.4f));
  const kernel::KernelLight point_light = kernel::make_kernel_light(to_punctual<float>(point)),
                            sun_light = kernel::make_kernel_light(to_punctual<float>(sun));
  const auto bits = [](float v) { return std::bit_cast<uint32_t>(v); };
  std::vector<int64_t> targets;
  for (int64_t target : hwy::SupportedAndGeneratedTargets())
    if (target <= HWY_AVX2) targets.push_back(target);
  for (int64_t target : targets) {
    hwy::SetSupportedTargetsForTest(target);
    SCOPED_TRACE(hwy::TargetName(target));
    hwy::AlignedFreeUniquePtr<float[]> point_storage, sun_storage;
    const kernel::RayPackets to_point = packets(point_storage), to_sun = packets(sun_storage);
    uint32_t point_lanes[kPackets], sun_lanes[kPackets];
    kernel::view_vectors(kCount, ptrs(position).data(), glm::value_ptr(eye), ptrs(to_eye).data());
    size_t expected_cast = 0;
    for (size_t i = 0; i < kCount; ++i)
      expected_cast += reached[i] > 0.0f;
    for (const auto &[rays, light, lanes] :
         {std::tuple(to_point, point_light, point_lanes), std::tuple(to_sun, sun_light, sun_lanes)}) {
      kernel::ray_origins(kCount, ptrs(position).data(), ptrs(ng).data(), rays);
      EXPECT_EQ(kernel::cast_lanes(kCount, reached.get(), rays, lanes), expected_cast);
      kernel::shadow_rays(kCount, light, lanes, rays);
    }
    for (size_t i = 0; i < kPadded; ++i) {
      const bool cast = i < kCount && reached[i] > 0.0f;
      for (const auto &[rays, lanes] : {std::pair(to_point, point_lanes), std::pair(to_sun, sun_lanes)}) {
        ASSERT_EQ(rays.valid[lane(i)], cast ? -1 : 0) << "valid " << i;
        ASSERT_EQ(lanes[i / 16] >> (i % 16) & 1u, cast ? 1u : 0u) << "lanes " << i;
        if (i / 16 == 2 || i / 16 == 9) {
          ASSERT_TRUE(std::isnan(rays.tfar[lane(i)])) << "a packet without lanes " << i;
        }
      }
      if (i >= kCount) continue;
      // Origins and view vectors for every sample, cast or not.
      const glm::vec3 o = offset_ray_origin(p[i], n[i]), v = glm::normalize(eye - p[i]);
      for (int c = 0; c < 3; ++c) {
        ASSERT_EQ(bits(to_point.origin[c][lane(i)]), bits(o[c])) << "origin " << i;
        ASSERT_EQ(bits(to_sun.origin[c][lane(i)]), bits(o[c])) << "origin " << i;
        ASSERT_EQ(bits(to_eye[size_t(c)][i]), bits(v[c])) << "view vector " << i;
      }
      ASSERT_EQ(bits(to_point.tnear[lane(i)]), bits(glm::length(o - p[i]))) << "tnear " << i;
      if (!cast) continue;
      const glm::vec3 to_light = glm::normalize(point.position - o);
      const float far = glm::dot(offset_ray_origin(point.position, -to_light) - o, to_light);
      for (int c = 0; c < 3; ++c) {
        ASSERT_EQ(bits(to_point.direction[c][lane(i)]), bits(to_light[c])) << "point light direction " << i;
        ASSERT_EQ(bits(to_sun.direction[c][lane(i)]), bits(-sun.direction[c])) << "directional " << i;
      }
      ASSERT_EQ(bits(to_point.tfar[lane(i)]), bits(far)) << "point light tfar " << i;
      ASSERT_TRUE(std::isinf(to_sun.tfar[lane(i)]));
    }
  }
  hwy::SetSupportedTargetsForTest(0);
}

} // namespace
} // namespace dsr
