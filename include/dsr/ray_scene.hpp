// Embree's view of a scene (docs/design.md §1): built from the same triangles as the rasterizer, one
// Embree mesh per primitive sharing dsr's vertex and index buffers, placed by one Embree instance
// per dsr instance; alpha-MASK materials are honoured by a filter function. Serves shadow rays
// (the lighting stage) and primary rays (`dsr validate`). Embree types stay out of this header.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>

#include "dsr/counters.hpp"
#include "dsr/scene.hpp"

namespace dsr {

#define DSR_RAY_SCENE_COUNTERS(X)                                                                                      \
  X(triangles, "bvh_triangles", Sum)                                                                                   \
  X(shared_vertex_buffers, "bvh_shared_vertex_buffers", Sum) /* primitives whose vertices Embree reads in place */     \
  X(copied_vertex_buffers, "bvh_copied_vertex_buffers", Sum) /* whose vertex storage lacked Embree's padding */

struct RaySceneStats {
  DSR_COUNTERS(RaySceneStats, DSR_RAY_SCENE_COUNTERS)
  double build_cpu_ms = 0.0, build_wall_ms = 0.0;
};

class RayScene {
public:
  // Builds the BVH over every opaque and alpha-MASK instance of `scene`. BLEND instances are
  // left out (as in the G-buffer) unless `transmissive_blend`: then shadow rays cross them and
  // are attenuated by (1 - alpha) at each, and primary rays ignore them. Keeps a reference to
  // `scene`, which must outlive it. Embree errors become dsr::Error.
  RayScene(const Scene &scene, RaySceneStats &stats, bool transmissive_blend = false);
  ~RayScene();
  RayScene(const RayScene &) = delete;
  RayScene &operator=(const RayScene &) = delete;

  bool transmissive_blend() const;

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
  uint64_t occluded(std::span<OcclusionPacket *const> packets, bool as_packet = true) const;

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
  void intersect(HitPacket &packet) const;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

} // namespace dsr
