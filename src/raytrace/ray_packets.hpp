// The ray packets dsr's stages trace through a RayScene: occlusion (shadow rays, in the lighting
// stage) and nearest hits (primary rays, in dsr validate). Laid out for Embree, so internal.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "dsr/ray_scene.hpp"

namespace dsr {

// Packets of up to 16 occlusion rays (structure of arrays, lanes with valid[i] == 0 are
// ignored), traced one after the other: sets, in each packet,
// occluded[i] to 1 when something opaque lies on the segment [tnear, tfar] of ray i, else 0,
// and transmittance[i] to the product of (1 - alpha) over the BLEND surfaces it crosses (1
// without transmissive BLEND; multiplied in increasing order of alpha, so that it does not
// depend on Embree's traversal order). Traced as
// one rtcOccluded16 packet each, or (`as_packet` false) as one rtcOccluded1 call per valid lane:
// the same answers, for measuring which is faster. Returns the time-stamp counter ticks spent in
// those Embree calls alone (its traversal and dsr's filter functions; not the reading of the
// results, nor the floating-point mode switch around the calls): the calls of a batch run back
// to back between two counter reads.
// The packet is 64-byte aligned, as Embree requires of 16-wide packets and their valid masks,
// and its rays are laid out as Embree's RTCRay16 (ray_scene.cpp checks each offset), so that
// rtcOccluded16 reads them in place. Embree overwrites tfar and nothing else, so time, mask, id
// and flags keep the values they are made with, and a packet can be traced again (another
// light's directions and segments from the same origins) without resetting them.
struct alignas(64) OcclusionPacket {
  float origin[3][16];
  float tnear[16];
  float direction[3][16];
  float time[16] = {};
  float tfar[16];
  uint32_t mask[16] = {~0u, ~0u, ~0u, ~0u, ~0u, ~0u, ~0u, ~0u, ~0u, ~0u, ~0u, ~0u, ~0u, ~0u, ~0u, ~0u};
  uint32_t id[16] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15};
  uint32_t flags[16] = {};
  int32_t valid[16];
  uint8_t occluded[16];
  float transmittance[16];
};
uint64_t trace_occlusion(const RayScene &rays, std::span<OcclusionPacket *const> packets, bool as_packet = true);

// The nearest hit of up to 16 rays as the rasterizer would see it (alpha test; back faces of
// single-sided materials ignored); instance = kNoHit (id.inst) where a ray hits nothing.
struct alignas(64) HitPacket {
  int32_t valid[16];
  float origin[3][16];
  float direction[3][16];
  float tfar[16];
  uint32_t instance[16], triangle[16];
  float t[16], u[16], v[16]; // barycentrics of the hit: (1 - u - v, u, v)
};
void trace_nearest(const RayScene &rays, HitPacket &packet);

} // namespace dsr
