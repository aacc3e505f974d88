// Ray-traced ambient occlusion: packets of 16 occlusion rays through Embree, each pixel's rays
// counted, so that its value is a whole number of rays over n whatever the order they are traced.
#include <chrono>
#include <cmath>
#include <numbers>
#include <vector>

#include <x86intrin.h>

#include <tbb/parallel_for.h>

#include "dsr/ambient_occlusion.hpp"
#include "dsr/error.hpp"
#include "dsr/sampling.hpp"
#include "dsr/shading.hpp"
#include "raytrace/ray_packets.hpp"

namespace dsr {
namespace {

constexpr int kMaxAoSamples = 4096;
constexpr float kTwoPi = 2.0f * std::numbers::pi_v<float>;
constexpr float kUnit24 = 1.0f / 16777216.0f; // 2^-24: a 24-bit integer as a float in [0, 1)

// The base-2 radical inverse of i: its bits mirrored about the binary point, 24 bits kept.
float radical_inverse2(uint32_t i) {
  i = (i << 16) | (i >> 16);
  i = ((i & 0x00ff00ffU) << 8) | ((i & 0xff00ff00U) >> 8);
  i = ((i & 0x0f0f0f0fU) << 4) | ((i & 0xf0f0f0f0U) >> 4);
  i = ((i & 0x33333333U) << 2) | ((i & 0xccccccccU) >> 2);
  i = ((i & 0x55555555U) << 1) | ((i & 0xaaaaaaaaU) >> 1);
  return float(i >> 8) * kUnit24;
}

float wrap(float x) { return x - std::floor(x); }

glm::vec3 read3(const GBuffer &gb, Layer layer, size_t i) {
  return {gb.plane(layer, 0)[i], gb.plane(layer, 1)[i], gb.plane(layer, 2)[i]};
}

} // namespace

glm::vec2 ao_sample_point(uint32_t i, uint32_t n, uint32_t pixel) {
  const uint32_t h0 = hash32(pixel), h1 = hash32(pixel ^ 0x9e3779b9U);
  return {wrap((float(i) + 0.5f) / float(n) + float(h0 >> 8) * kUnit24),
          wrap(radical_inverse2(i) + float(h1 >> 8) * kUnit24)};
}

glm::vec3 cosine_hemisphere_direction(glm::vec2 u, const glm::vec3 &n) {
  const float r = std::sqrt(u.x), phi = kTwoPi * u.y;
  const float x = r * std::cos(phi), y = r * std::sin(phi), z = std::sqrt(std::max(0.0f, 1.0f - u.x));
  // Duff et al. 2017, listing 3.
  const float sign = std::copysign(1.0f, n.z);
  const float a = -1.0f / (sign + n.z), b = n.x * n.y * a;
  const glm::vec3 t(1.0f + sign * n.x * n.x * a, sign * b, -sign * n.x);
  const glm::vec3 bt(b, sign + n.y * n.y * a, -n.y);
  return x * t + y * bt + z * n;
}

void ray_traced_ao(const RayScene &rays, const GBuffer &gb, const AoSettings &s, Plane<float> &ao,
                   AoCounters &counters) {
  if (!(s.radius > 0.0f) || !std::isfinite(s.radius)) throw Error("ao.radius", "must be a finite number > 0");
  if (s.samples < 1 || s.samples > kMaxAoSamples)
    throw Error("ao.samples", "must be within 1..4096, not " + std::to_string(s.samples));
  const size_t n = gb.pixel_count();
  size_plane(ao, n);
  const Layer normal_layer = s.normal == AoNormal::Geometric ? Layer::Ng : Layer::N;
  const uint32_t samples = uint32_t(s.samples);
  std::vector<AoCounters> row_counters(size_t(gb.height));
  std::vector<uint64_t> row_trace_ticks(size_t(gb.height), 0);
  const auto start = std::chrono::steady_clock::now();
  const uint64_t start_ticks = __rdtsc();
  tbb::parallel_for(0, gb.height, [&](int y) {
    // A row's packets, kept per thread: allocated afresh for each row they were a page fault
    // every 4 KB (at 16 rays a pixel 95 % of the stage's time, the kernel's).
    thread_local std::vector<OcclusionPacket> packets;
    thread_local std::vector<uint32_t> owner; // the pixel of each ray
    thread_local std::vector<OcclusionPacket *> pointers;
    thread_local std::vector<uint32_t> open_rays;
    packets.clear();
    owner.clear();
    pointers.clear();
    for (int x = 0; x < gb.width; ++x) {
      const size_t i = size_t(y) * size_t(gb.width) + size_t(x);
      ao[i] = 1.0f;
      if (!gb.covered(i)) continue;
      const glm::vec3 p = read3(gb, Layer::P, i), ng = read3(gb, Layer::Ng, i);
      const glm::vec3 normal = glm::normalize(read3(gb, normal_layer, i));
      const glm::vec3 origin = offset_ray_origin(p, ng);
      const float tnear = glm::length(origin - p);
      for (uint32_t k = 0; k < samples; ++k) {
        const size_t ray = owner.size();
        if (ray % 16 == 0) packets.emplace_back();
        OcclusionPacket &packet = packets.back();
        const size_t lane = ray % 16;
        const glm::vec3 d = cosine_hemisphere_direction(ao_sample_point(k, samples, uint32_t(i)), normal);
        for (int c = 0; c < 3; ++c) {
          packet.origin[c][lane] = origin[c];
          packet.direction[c][lane] = d[c];
        }
        packet.tnear[lane] = tnear;
        packet.tfar[lane] = s.radius;
        packet.valid[lane] = -1;
        owner.push_back(uint32_t(i));
      }
    }
    if (owner.empty()) return;
    for (size_t lane = owner.size() % 16; lane != 0 && lane < 16; ++lane)
      packets.back().valid[lane] = 0;
    for (OcclusionPacket &p : packets)
      pointers.push_back(&p);
    row_trace_ticks[size_t(y)] = trace_occlusion(rays, pointers);
    open_rays.assign(size_t(gb.width), 0);
    for (size_t r = 0; r < owner.size(); ++r) {
      const bool occluded = packets[r / 16].occluded[r % 16] != 0;
      open_rays[owner[r] - size_t(y) * size_t(gb.width)] += occluded ? 0 : 1;
      row_counters[size_t(y)].rays_occluded += occluded;
    }
    row_counters[size_t(y)].rays += owner.size();
    for (int x = 0; x < gb.width; ++x) {
      const size_t i = size_t(y) * size_t(gb.width) + size_t(x);
      if (gb.covered(i)) ao[i] = float(open_rays[size_t(x)]) / float(samples);
    }
  });
  for (const AoCounters &c : row_counters) {
    counters.rays += c.rays;
    counters.rays_occluded += c.rays_occluded;
  }
  // Time-stamp counter ticks to nanoseconds at the rate the counter ran meanwhile (as the shadow
  // rays' time is measured: a steady_clock read per row would cost more than it measures).
  uint64_t trace_ticks = 0;
  for (uint64_t t : row_trace_ticks)
    trace_ticks += t;
  const double ns =
      double(std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - start).count());
  const uint64_t ticks = __rdtsc() - start_ticks;
  if (ticks > 0) counters.trace_ns += uint64_t(double(trace_ticks) * ns / double(ticks));
}

} // namespace dsr
