// Ray-traced ambient occlusion: packets of 16 occlusion rays through Embree, each pixel's rays
// counted, so that its value is a whole number of rays over n whatever the order they are traced.
#include <algorithm>
#include <array>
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
constexpr float kHalfPi = 0.5f * std::numbers::pi_v<float>;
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

// The Hammersley point i of n before its rotation.
glm::vec2 hammersley(uint32_t i, uint32_t n) { return {(float(i) + 0.5f) / float(n), radical_inverse2(i)}; }

// A pixel's Cranley-Patterson shift: two 24-bit hashes of its index.
glm::vec2 pixel_shift(uint32_t pixel) {
  return {float(hash32(pixel) >> 8) * kUnit24, float(hash32(pixel ^ 0x9e3779b9U) >> 8) * kUnit24};
}

// sin and cos of 2 pi u for u in [0, 1): the quadrant from 4u, then the Taylor polynomials of
// degree 11 and 12 over [0, pi/2) (within 2.1e-7 of sin and cos of 2 pi u over 2^24 points),
// branch-free so that a loop of them vectorizes. dsr's own rather than libm's: the rays' cost
// was a third in sincosf.
[[gnu::always_inline]] inline void sin_cos_2pi(float u, float &s, float &c) {
  const float q = u * 4.0f, quadrant = std::floor(q);
  const float x = (q - quadrant) * kHalfPi, x2 = x * x;
  const float sn =
      x * (1.0f +
           x2 * (-1.0f / 6.0f +
                 x2 * (1.0f / 120.0f + x2 * (-1.0f / 5040.0f + x2 * (1.0f / 362880.0f + x2 * (-1.0f / 39916800.0f))))));
  const float cs =
      1.0f + x2 * (-0.5f + x2 * (1.0f / 24.0f +
                                 x2 * (-1.0f / 720.0f + x2 * (1.0f / 40320.0f + x2 * (-1.0f / 3628800.0f +
                                                                                      x2 * (1.0f / 479001600.0f))))));
  const int k = int(quadrant) & 3; // turn (cos, sin) by k quarter turns
  s = k == 0 ? sn : k == 1 ? cs : k == 2 ? -sn : -cs;
  c = k == 0 ? cs : k == 1 ? -sn : k == 2 ? -cs : sn;
}

// Duff et al. 2017, listing 3: tangent and bitangent of the unit normal n.
struct HemisphereBasis {
  glm::vec3 t, b, n;
};
HemisphereBasis hemisphere_basis(const glm::vec3 &n) {
  const float sign = std::copysign(1.0f, n.z);
  const float a = -1.0f / (sign + n.z), b = n.x * n.y * a;
  return {glm::vec3(1.0f + sign * n.x * n.x * a, sign * b, -sign * n.x), glm::vec3(b, sign + n.y * n.y * a, -n.y), n};
}

// The sample points as every pixel's directions start from them: u.x, and the sine and cosine
// of the azimuth 2 pi u.y.
struct AzimuthPoints {
  std::vector<float> u0, sin, cos;
};

// A pixel's Cranley-Patterson shift in the same form: shift.x, and the sine and cosine of 2 pi shift.y.
struct AzimuthShift {
  float u0, sin, cos;
};

// The directions of the n points, each shifted modulo 1 by `shift`, into x, y and z: Malley's
// method, the unit disc's uniform point (sqrt(u.x), 2 pi u.y) lifted to the hemisphere of the
// basis; the shifted azimuth's sine and cosine by angle addition (2 pi u.y is periodic: the
// shift needs no wrapping), four products a ray instead of a polynomial. One loop over the
// points, so that it vectorizes (restrict: too many pointers for GCC to check at run time);
// cloned for AVX-512 where the machine has it, which computes the same IEEE operations (no
// contraction) and so the same directions.
[[gnu::target_clones("avx512f", "default")]] void
cosine_directions(const float *__restrict point_u0, const float *__restrict point_sin,
                  const float *__restrict point_cos, uint32_t n, AzimuthShift shift, const HemisphereBasis &basis,
                  float *__restrict x, float *__restrict y, float *__restrict z) {
  for (uint32_t k = 0; k < n; ++k) {
    const float u0 = wrap(point_u0[k] + shift.u0);
    const float s = point_sin[k] * shift.cos + point_cos[k] * shift.sin;
    const float c = point_cos[k] * shift.cos - point_sin[k] * shift.sin;
    const float r = std::sqrt(u0), dx = r * c, dy = r * s, dz = std::sqrt(std::max(0.0f, 1.0f - u0));
    x[k] = dx * basis.t.x + dy * basis.b.x + dz * basis.n.x;
    y[k] = dx * basis.t.y + dy * basis.b.y + dz * basis.n.y;
    z[k] = dx * basis.t.z + dy * basis.b.z + dz * basis.n.z;
  }
}

// Rays a chunk of a row traces together: at 16 rays a pixel its packets (1 KB each) stay in the
// core's L2 from their writing to their counting.
constexpr int kChunkPixels = 32;

// What a chunk's pixels' rays share: origin, tnear, hemisphere basis and Cranley-Patterson shift,
// one array per component.
struct ChunkFrames {
  float origin[3][kChunkPixels], tnear[kChunkPixels];
  float t[3][kChunkPixels], b[3][kChunkPixels], n[3][kChunkPixels];
  float shift_u0[kChunkPixels], shift_sin[kChunkPixels], shift_cos[kChunkPixels];
};

// The frames of pixels first .. first + count - 1 of one row (covered or not: the sky's are
// computed and never read), in one loop over the pixels so that it vectorizes; the same IEEE
// operations as glm::normalize, hemisphere_basis, offset_ray_origin, glm::length and pixel_shift,
// so the same values.
[[gnu::target_clones("avx512f", "default")]] void chunk_frames(const GBuffer &gb, Layer normal_layer, size_t first,
                                                               int count, ChunkFrames &f) {
  const float *px = gb.plane(Layer::P, 0) + first, *py = gb.plane(Layer::P, 1) + first,
              *pz = gb.plane(Layer::P, 2) + first;
  const float *gx = gb.plane(Layer::Ng, 0) + first, *gy = gb.plane(Layer::Ng, 1) + first,
              *gz = gb.plane(Layer::Ng, 2) + first;
  const float *nx = gb.plane(normal_layer, 0) + first, *ny = gb.plane(normal_layer, 1) + first,
              *nz = gb.plane(normal_layer, 2) + first;
  for (int k = 0; k < count; ++k) {
    const glm::vec3 p(px[k], py[k], pz[k]), ng(gx[k], gy[k], gz[k]), shading(nx[k], ny[k], nz[k]);
    const HemisphereBasis basis = hemisphere_basis(glm::normalize(shading));
    const glm::vec3 origin = offset_ray_origin(p, ng);
    const glm::vec2 shift = pixel_shift(uint32_t(first) + uint32_t(k));
    for (int c = 0; c < 3; ++c) {
      f.origin[c][k] = origin[c];
      f.t[c][k] = basis.t[c];
      f.b[c][k] = basis.b[c];
      f.n[c][k] = basis.n[c];
    }
    f.tnear[k] = glm::length(origin - p);
    f.shift_u0[k] = shift.x;
    sin_cos_2pi(shift.y, f.shift_sin[k], f.shift_cos[k]);
  }
}

} // namespace

glm::vec2 ao_sample_point(uint32_t i, uint32_t n, uint32_t pixel) {
  const glm::vec2 base = hammersley(i, n), shift = pixel_shift(pixel);
  return {wrap(base.x + shift.x), wrap(base.y + shift.y)};
}

glm::vec3 cosine_hemisphere_direction(glm::vec2 u, const glm::vec3 &n) {
  glm::vec3 d;
  float s, c;
  sin_cos_2pi(u.y, s, c);
  // No shift: u.x + 0 is u.x, s 1 + c 0 is s and c 1 - s 0 is c.
  cosine_directions(&u.x, &s, &c, 1, AzimuthShift{0.0f, 0.0f, 1.0f}, hemisphere_basis(n), &d.x, &d.y, &d.z);
  return d;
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
  AzimuthPoints points; // the same at every pixel but for its shift
  points.u0.resize(samples);
  points.sin.resize(samples);
  points.cos.resize(samples);
  for (uint32_t k = 0; k < samples; ++k) {
    const glm::vec2 u = hammersley(k, samples);
    points.u0[k] = u.x;
    sin_cos_2pi(u.y, points.sin[k], points.cos[k]);
  }
  tbb::parallel_for(0, gb.height, [&](int y) {
    // A chunk's packets, kept per thread: allocated afresh they
    // were a page fault every 4 KB (at 16 rays a pixel 95 % of the stage's time, the kernel's).
    thread_local std::vector<OcclusionPacket> packets;
    thread_local std::vector<OcclusionPacket *> pointers;
    std::array<uint32_t, kChunkPixels> traced; // the chunk's covered pixels; pixel k's rays are k n .. k n + n - 1
    ChunkFrames frames;
    const size_t row = size_t(y) * size_t(gb.width);
    for (int x0 = 0; x0 < gb.width; x0 += kChunkPixels) {
      const int x1 = std::min(x0 + kChunkPixels, gb.width);
      // Reused: Embree writes tfar alone, so the members packets are made with stay as made.
      packets.resize(std::max(packets.size(), (size_t(x1 - x0) * samples + 15) / 16));
      chunk_frames(gb, normal_layer, row + size_t(x0), x1 - x0, frames);
      size_t pixels = 0, ray = 0;
      for (int x = x0; x < x1; ++x) {
        const size_t i = row + size_t(x);
        ao[i] = 1.0f;
        if (!gb.covered(i)) continue;
        traced[pixels++] = uint32_t(i);
        const int f = x - x0;
        const HemisphereBasis basis{{frames.t[0][f], frames.t[1][f], frames.t[2][f]},
                                    {frames.b[0][f], frames.b[1][f], frames.b[2][f]},
                                    {frames.n[0][f], frames.n[1][f], frames.n[2][f]}};
        const AzimuthShift shift{frames.shift_u0[f], frames.shift_sin[f], frames.shift_cos[f]};
        for (uint32_t k = 0; k < samples;) { // straight into the packets, a run of lanes at a time
          const size_t lane = ray % 16;
          OcclusionPacket &packet = packets[ray / 16];
          const size_t run = std::min<size_t>(16 - lane, samples - k);
          cosine_directions(&points.u0[k], &points.sin[k], &points.cos[k], uint32_t(run), shift, basis,
                            &packet.direction[0][lane], &packet.direction[1][lane], &packet.direction[2][lane]);
          for (int c = 0; c < 3; ++c)
            std::fill_n(&packet.origin[c][lane], run, frames.origin[c][f]);
          std::fill_n(&packet.tnear[lane], run, frames.tnear[f]);
          std::fill_n(&packet.tfar[lane], run, s.radius);
          std::fill_n(&packet.valid[lane], run, -1);
          k += uint32_t(run);
          ray += run;
        }
      }
      if (pixels == 0) continue;
      const size_t used = (ray + 15) / 16;
      for (size_t lane = ray % 16; lane != 0 && lane < 16; ++lane)
        packets[used - 1].valid[lane] = 0;
      pointers.clear();
      for (size_t k = 0; k < used; ++k)
        pointers.push_back(&packets[k]);
      row_trace_ticks[size_t(y)] += trace_occlusion(rays, pointers);
      uint32_t occluded_rays = 0;
      for (size_t k = 0; k < pixels; ++k) {
        uint32_t occluded = 0; // summed in a register, each answer 0 or 1, a packet's lanes at a time
        for (size_t r = k * samples, end = r + samples; r < end;) {
          const size_t lane = r % 16, run = std::min<size_t>(16 - lane, end - r);
          const uint8_t *answers = packets[r / 16].occluded + lane;
          for (size_t l = 0; l < run; ++l)
            occluded += answers[l];
          r += run;
        }
        ao[traced[k]] = float(samples - occluded) / float(samples);
        occluded_rays += occluded;
      }
      row_counters[size_t(y)].rays_occluded += occluded_rays;
      row_counters[size_t(y)].rays += ray;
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
