// What triangle setup hands to tile rasterization (as llvmpipe's lp_scene.h does its bins): the
// fixed-point constants of docs/design.md §3, triangle records in window space, the chunks that
// hold them binned by tile, the viewport's tiles and the instances the pass draws.
#pragma once

#include <algorithm>
#include <cstdint>
#include <span>
#include <vector>

#include <glm/glm.hpp>

#include "dsr/geometry_pass.hpp"
#include "dsr/plane.hpp"
#include "dsr/scene.hpp"
#include "limits/memory_budget.hpp"

namespace dsr {

constexpr int kSubpixelBits = 8; // window coordinates snap to 1/256 pixel (§3)
constexpr int64_t kSubpixel = int64_t(1) << kSubpixelBits;
constexpr uint32_t kNoRecord = 0xFFFFFFFFu; // a sample no triangle covers

enum RecordFlags : uint8_t {
  kBackFace = 1 << 0,  // a back face of a double-sided material: normals are flipped
  kSwapped = 1 << 1,   // vertices 1 and 2 were swapped to make the window-space area positive
  kClipped = 1 << 2,   // barycentrics map through the record's clip_bary matrix
  kAlphaMask = 1 << 3, // alpha MASK: the sample is discarded below the cutoff
};

// A triangle after clipping, projection and snapping, ready to rasterize: vertex order gives
// a positive window-space area, so the interior is where all three edge functions are >= 0.
struct TriangleRecord {
  int32_t x[3], y[3]; // window coordinates in 1/256 pixel
  float z[3];         // window depth
  float inv_w[3];
  int64_t area;      // twice the window-space area, in (1/256 pixel)^2
  uint32_t instance; // index into Bins::visible
  uint32_t triangle;
  uint32_t clip_bary; // index into the chunk's clip_bary (3 columns) when kClipped
  uint8_t flags;
  int16_t px0, py0, px1, py1; // inclusive pixel bounds of the sample positions it may cover
};

// Setup's unit of work: fixed, so that results do not depend on threads; as many triangles as
// one huge page holds records of (26,214), so that a chunk's records and its binned copies
// take a huge page each (Plane).
constexpr uint32_t kTrianglesPerChunk = uint32_t(kHugePageBytes / sizeof(TriangleRecord));

// A run of one instance's triangles, set up by one task: its records binned by tile.
struct Chunk {
  uint32_t instance = 0;
  uint32_t first_triangle = 0, triangle_end = 0;
  Plane<TriangleRecord> records;
  std::vector<glm::mat3> clip_bary;   // columns: original barycentrics of each record vertex
  std::vector<uint32_t> tile_offsets; // CSR over tiles
  // Copies of the records in tile order (CSR by tile_offsets): a tile reads its triangles
  // sequentially instead of gathering them from all over `records`.
  Plane<TriangleRecord> binned; // resized unfilled: the counting sort writes every element
  GeometryCounters counters;
};

// A vertex in window space as a triangle record holds it: position snapped to 1/256 pixel, depth, 1/w.
struct WindowVertex {
  int32_t x, y;
  float z, inv_w;
};

static_assert(2 * sizeof(TriangleRecord) + 3 * (sizeof(glm::vec4) + sizeof(uint16_t) + sizeof(WindowVertex)) <=
                  kBytesPerInstancedTriangle,
              "the memory limits' estimate per triangle must hold what the geometry pass allocates");

struct TileRect {
  int x0, y0, x1, y1; // inclusive pixel bounds
  int width() const { return x1 - x0 + 1; }
  size_t count() const { return size_t(width()) * size_t(y1 - y0 + 1); }
};

struct Viewport {
  int width, height, tile, tiles_x, tiles_y;
  int tile_count() const { return tiles_x * tiles_y; }
  TileRect tile_rect(int t) const {
    const int x0 = (t % tiles_x) * tile, y0 = (t / tiles_x) * tile;
    return {x0, y0, std::min(x0 + tile, width) - 1, std::min(y0 + tile, height) - 1};
  }
};

// An instance the pass draws, with what every stage after setup reads of it.
struct InstanceView {
  const Instance *inst;
  const Primitive *prim;
  const Material *material;
  uint32_t scene_index; // in scene.instances (the id.inst of its pixels)
  uint32_t material_id;
  glm::mat4 object_to_clip;
  bool textured; // the material samples a texture: interpolation needs screen derivatives
};

// Which instances a pass draws: the G-buffer's (opaque and alpha MASK) or the forward pass's (alpha BLEND).
enum class PassKind { Opaque, Blend };

// The pass's triangles, set up and binned once for every sample position of `span`.
struct Bins {
  Viewport view;
  SampleSpan span;
  std::vector<InstanceView> visible;
  std::vector<uint32_t> object_rank; // BLEND pass: each visible instance's place back to front
  std::span<Chunk> chunks;           // the workspace's chunks in use, in submission order
  GeometryCounters counters;         // setup's, with the chunks' summed in
};

// The geometry pass's working memory, kept between renders (include/dsr/geometry_pass.hpp).
struct GeometryWorkspace::Buffers {
  // Resized unfilled: transform_vertices writes clip and codes whole, window where it is read.
  Plane<glm::vec4> clip;      // clip-space position of every visible instance's vertices
  Plane<uint16_t> codes;      // their outcodes
  Plane<WindowVertex> window; // their window positions, where no clipping is needed
  std::vector<Chunk> chunks;  // triangle records and tile bins, in submission order; a render
                              // uses a prefix, the rest keep their memory for later renders
};

// The pass's counters: setup's, plus those of `tiles` (one per tile), with triangles_culled the
// sum of its reasons.
GeometryCounters pass_counters(const Bins &bins, const std::vector<GeometryCounters> &tiles);

} // namespace dsr
