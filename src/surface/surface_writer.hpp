// The G-buffer writer: a surface point (instance, triangle, barycentrics and their screen
// derivatives) into every G-buffer layer, with the encodings of the G-buffer format
// (docs/design.md §4, §8). The rasterizer's resolve and validate's ray-traced G-buffer both
// write through it, so the two cannot drift apart.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include <glm/glm.hpp>

#include "dsr/camera.hpp"
#include "dsr/gbuffer.hpp"
#include "dsr/geometry_pass.hpp"
#include "dsr/scene.hpp"
#include "texture/surface_textures.hpp"

namespace dsr {

// What the writer reads for every pixel of a pass.
struct SurfaceWriter {
  const Scene &scene;
  const Camera &camera;
  LayerSet layers;
  GBufferFormat format;
  int anisotropy;                                  // texture filtering's maximum anisotropy
  int width, height;                               // the image, for rebuilding P from depth
  SamplePosition sample;                           // where the pixels are sampled
  glm::mat4 camera_to_world;                       // inverted in double
  std::vector<std::pair<Layer, int>> sky_channels; // float planes whose sky pixels get the clear value

  SurfaceWriter(const Scene &scene, const Camera &camera, LayerSet layers, GBufferFormat format, int anisotropy,
                int width, int height, SamplePosition sample, LayerSet sky_layers);
};

// The triangle a run of pixels sees, as the writer reads it.
struct SurfaceTriangle {
  const Instance *inst = nullptr;
  const Primitive *prim = nullptr;
  const Material *material = nullptr;
  uint32_t scene_index = 0; // in scene.instances
  uint32_t material_id = 0;
  uint32_t triangle = 0;
  const uint32_t *tri = nullptr; // its three vertex indices
  bool back_face = false;        // seen from behind: normals face the viewer
  glm::vec3 ng{0.0f};            // geometric_normal(), when the writer needs it (Ng, or N without NORMAL)
};

// The triangle's unit normal in world space (the cross product of its counter-clockwise edges),
// negated on a back face.
glm::vec3 geometric_normal(const Primitive &prim, const Instance &inst, const uint32_t *tri, bool back_face);

SurfaceTriangle surface_triangle(const SurfaceWriter &writer, uint32_t scene_index, uint32_t triangle, bool back_face);

// Writes every layer of `writer.layers` at `pixel` (px, py) from the surface point at barycentrics
// `ip` (derivatives zero: textures at level 0). `hit`, when given, is the point's world position
// (a ray's hit point), which Z and P then use; otherwise the interpolated position, and P rebuilt
// from gbuffer.depth when the format says so. Non-finite values become 0, counted; `alpha`
// (optional) gets the base colour's alpha.
void write_surface(const SurfaceWriter &writer, const SurfaceTriangle &t, const Interpolant &ip, const glm::vec3 *hit,
                   int px, int py, size_t pixel, GBuffer &gbuffer, float *alpha, GeometryCounters &counters);

// Writes the sky at `count` pixels from `first`: the clear value in the sky channels, no hit in the ids.
void write_sky(const SurfaceWriter &writer, size_t first, size_t count, GBuffer &gbuffer);

} // namespace dsr
