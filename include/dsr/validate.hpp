// `dsr validate`: the rasterizer checked against ray casting. One primary ray through each pixel
// centre with the render's exact camera (Embree, the same triangles, the same alpha test and
// back-face rule) gives a ray-traced G-buffer that is compared with the rasterized one.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dsr/ray_scene.hpp"
#include "dsr/render.hpp"

namespace dsr {

// Each pixel's class: the same surface (or sky) in both; a different one where an id changes
// within the 3x3 neighbourhood in either buffer (sub-pixel snapping may move coverage there); or
// a different one in the interior of a surface, which is a bug.
enum class PixelClass : uint8_t { Agree, Edge, Interior };

struct ValidationReport {
  int width = 0, height = 0;
  uint64_t agree = 0, edge = 0, interior = 0;
  uint64_t both_sky = 0;
  // On agreeing surface pixels: |z_raster - z_ray| / z_ray, the angle between the normals, and how
  // many exceed their per-pixel tolerance (docs/design.md §3's 1/256-pixel snapping plus float32
  // rounding; see README).
  double max_relative_depth_error = 0.0;
  double max_ng_angle_deg = 0.0, max_n_angle_deg = 0.0;
  uint64_t depth_over_tolerance = 0, normal_over_tolerance = 0;
  uint64_t n_not_compared = 0; // normal-mapped surfaces: the ray has no texture LOD to match
  // Both G-buffers shaded with the same lights, unshadowed: the relative difference
  // |raster - traced| / max(traced, 1% of the image's brightest) per channel on agreeing pixels.
  // Reported, not checked: textures are sampled at level 0 for a ray, at the rasterizer's LOD
  // otherwise, and the tolerance of N carries into the BRDF.
  double max_beauty_relative_error = 0.0, max_beauty_relative_error_textured = 0.0;
  double mean_beauty_relative_error = 0.0;
  double raster_cpu_ms = 0.0, ray_cpu_ms = 0.0; // the same visibility (ids, depth, P, Ng) made both ways
  std::vector<PixelClass> classes;              // per pixel, row-major
  std::vector<float> depth_error;               // per pixel, relative (0 where not compared)

  bool passed() const { return interior == 0 && depth_over_tolerance == 0 && normal_over_tolerance == 0; }
  std::string to_json() const;
};

// Rasterizes and ray-casts `scene` with the camera and size of `settings`, on the calling
// thread's TBB arena.
ValidationReport validate(const Scene &scene, const RenderSettings &settings, const RayScene &rays,
                          const std::vector<Light> *lights = nullptr);

} // namespace dsr
