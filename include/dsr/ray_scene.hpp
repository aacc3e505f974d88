// Embree's view of a scene (docs/design.md §1): built from the same triangles as the rasterizer, one
// Embree mesh per primitive sharing dsr's vertex and index buffers, placed by one Embree instance
// per dsr instance; alpha-MASK materials are honoured by a filter function. Serves shadow rays
// (the lighting stage) and primary rays (`dsr validate`). Embree types, and the ray packets dsr's
// stages trace (src/raytrace/ray_packets.hpp), stay out of this header.
#pragma once

#include <memory>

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

  // dsr's own stages trace rays through it (src/raytrace/ray_packets.hpp); Impl stays in ray_scene.cpp.
  struct Impl;
  const Impl &impl() const { return *impl_; }

private:
  std::unique_ptr<Impl> impl_;
};

} // namespace dsr
