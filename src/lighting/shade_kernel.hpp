// The lighting stage's inner loop: the Cook-Torrance terms of include/dsr/shading.hpp evaluated
// for a block of G-buffer samples against a list of lights, vectorized across samples with
// Highway and dispatched at run time to the widest target the CPU has (AVX2 or AVX-512).
//
// Every lane performs the same IEEE operations in the same order on every target (FMA on both,
// exact division and square root, no approximate reciprocals), so the result does not depend on
// the vector width: AVX2 and AVX-512 machines write byte-identical images.
#pragma once

#include <cstddef>
#include <cstdint>

#include "dsr/shading.hpp"

namespace dsr::kernel {

// A light as the kernel reads it, with its per-light constants computed once.
struct KernelLight {
  PunctualType type = PunctualType::Point;
  float position[3] = {0, 0, 0};
  float to_light[3] = {0, 0, 1};   // directional: -direction
  float direction[3] = {0, 0, -1}; // spot: where it shines
  float radiance[3] = {0, 0, 0};   // color * intensity
  float inv_range = 0.0f;          // 1 / range; 0: no range window
  float spot_scale = 0.0f, spot_offset = 0.0f;
};

KernelLight make_kernel_light(const PunctualLight<float> &light);

// Samples in structure-of-arrays planes; every plane holds `capacity` floats, a multiple of the
// widest vector, and lanes past `count` are read but their results are ignored.
struct SampleBlock {
  size_t count = 0;
  const float *position[3];
  const float *normal[3];
  const float *to_eye[3];
  const float *base_color[3];
  const float *metallic;
  const float *perceptual_roughness;
  float min_roughness = 0.0f; // the perceptual-roughness floor (LightingSettings::min_roughness)
  float *diffuse[3];          // written: the sum over the lights
  float *specular[3];         // written
};

// The widest vector the kernel uses, in floats: block planes are padded to a multiple of it.
constexpr size_t kMaxLanes = 16;

// Sums evaluate_light() over `list` for each sample of the block, times the light's visibility
// visibility[k * stride + i] in [0, 1] of light list[k] at sample i (0 occluded, 1 unoccluded,
// between: the transmittance of BLEND surfaces on the way; nullptr: all visible). Returns the number of sample-light
// pairs whose non-finite result was replaced by 0.
uint64_t shade_block(const SampleBlock &block, const KernelLight *lights, const uint32_t *list, size_t list_size,
                     MaterialMix mix, const float *visibility, size_t stride);

// reached[k * stride + i] = 1 where light list[k] contributes at sample i before shadowing (NoL > 0,
// inside range and cone: evaluate_light()'s `reached`), else 0. `stride` >= the block's padded count.
void mark_reached(const SampleBlock &block, const KernelLight *lights, const uint32_t *list, size_t list_size,
                  float *reached, size_t stride);

// The unit vectors from `count` sample positions to the eye (planes padded to kMaxLanes,
// vector-aligned): glm::normalize(eye - position) with its scalar float operations in order.
void view_vectors(size_t count, const float *const position[3], const float eye[3], float *const to_eye[3]);

// Shadow rays in packets of 16 lanes, as Embree's RTCRay16 lays them out: lane j of packet p of a
// field f is f[p * stride + j], sample 16 p + j of the tile. stride = 16: plain planes.
struct RayPackets {
  float *origin[3];
  float *tnear;
  float *direction[3];
  float *tfar;
  int32_t *valid;
  size_t stride; // in 4-byte elements, a multiple of 16; the fields vector-aligned
};

// The shadow ray origins of `count` samples (planes padded to kMaxLanes, vector-aligned), all
// packets in one call: offset_ray_origin(position, ng) and tnear = |origin - position|, the scalar
// float operations in the same order, so the same on every target and as a scalar loop would make them.
void ray_origins(size_t count, const float *const position[3], const float *const ng[3], const RayPackets &rays);

// The lanes one light casts in: those of the `count` samples whose reached[i] > 0
// (mark_reached()); valid = -1 there, 0 elsewhere (padding lanes past `count` too), and bit j of
// lanes[p] set for lane j of packet p. Returns how many lanes are set.
size_t cast_lanes(size_t count, const float *reached, const RayPackets &rays, uint32_t *lanes);

// The rays of one light in the lanes cast_lanes() set (packets without any are left as they are):
// direction and tfar toward a point or spot light, ending short of it by the light's own
// offset_ray_origin() (docs/design.md §6), or along -direction without end for a directional light. The
// scalar float operations of glm::normalize, offset_ray_origin and glm::dot in the same order (no
// FMA), so the rays are the same on every target and as a scalar loop would make them.
void shadow_rays(size_t count, const KernelLight &light, const uint32_t *lanes, const RayPackets &rays);

// The name of the Highway target shade_block() dispatches to on this CPU, e.g. "AVX3".
const char *shade_block_target();

} // namespace dsr::kernel
