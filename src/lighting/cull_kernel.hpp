// Light culling's inner loops: light spheres tested against a view-space box and a range of tiles,
// vectorized across lights with Highway (AVX2 or AVX-512, dispatched at run time).
//
// A sphere (c, r) meets a box when |c - clamp(c, min, max)|^2 <= r^2, evaluated as GLM's scalar
// float operations in order on every lane (no FMA), so the lists are the same on every target.
#pragma once

#include <cstddef>
#include <cstdint>

namespace dsr::kernel {

// Light spheres in structure-of-arrays planes. A sphere reaches the tiles [tile_first, tile_last]
// of the tile rows [row_first, row_last] at most (its screen rectangle); padding entries have
// tile_first = +infinity.
struct Spheres {
  float *center[3]; // view space
  float *radius2;   // radius * radius; +infinity for a light that reaches every tile
  float *tile_first;
  float *tile_last;
  float *row_first;
  float *row_last;
  uint32_t *light; // the light's index
};

// The widest vector the culling kernel uses, in floats: sphere counts are padded to a multiple of it.
constexpr size_t kCullLanes = 16;

// Copies to `out`, in order, the spheres of [0, count) whose rows overlap [rows_first, rows_last],
// whose tiles overlap [tiles_first, tiles_last] and that meet the box [box_min, box_max]; returns
// how many. `in` is only read; `out` has room for `count`.
size_t filter_spheres(const Spheres &in, size_t count, float rows_first, float rows_last, float tiles_first,
                      float tiles_last, const float box_min[3], const float box_max[3], const Spheres &out);

// Writes to `out`, in order, the lights of the spheres [0, count) that meet the box and whose tile
// range holds `tile`; returns how many. `out` has room for `count`.
size_t lights_meeting_box(const Spheres &in, size_t count, float tile, const float box_min[3], const float box_max[3],
                          uint32_t *out);

} // namespace dsr::kernel
