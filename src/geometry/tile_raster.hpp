// Rasterization within one tile (the job of llvmpipe's lp_rast_tri.c): every sample of the tile
// that a binned triangle covers under the top-left rule, with its interpolated window depth, in
// submission order. What a pass does with a covered sample (depth test, alpha test, fragment
// list) is the caller's.
#pragma once

#include <algorithm>
#include <utility>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "geometry/bins.hpp"
#include "geometry/edge.hpp"

namespace dsr {

// The triangles a tile has rasterized, in order: a covered sample names its triangle by its index here.
using VisitedRecords = std::vector<std::pair<const TriangleRecord *, const Chunk *>>;

// Calls f(tile) for every tile of `view`, in parallel, one task per tile.
template <typename F> void for_each_tile_parallel(const Viewport &view, F f) {
  tbb::parallel_for(
      tbb::blocked_range<int>(0, view.tile_count(), 1),
      [&](const tbb::blocked_range<int> &r) {
        for (int t = r.begin(); t != r.end(); ++t)
          f(t);
      },
      tbb::simple_partitioner());
}

// Calls covered(local, px, py, z, record, chunk, ref) for each sample of tile `tile` (bounds `rect`)
// inside a binned triangle, at sample position `sample` of each pixel, triangles in submission
// order; `visited[ref]` is the triangle, `local` the pixel's index in the tile.
template <typename Covered>
void rasterize_tile(const Bins &bins, int tile, const TileRect &rect, SamplePosition sample, VisitedRecords &visited,
                    Covered &&covered) {
  const int tw = rect.width();
  for (const Chunk &chunk : bins.chunks) {
    for (uint32_t k = chunk.tile_offsets[size_t(tile)]; k < chunk.tile_offsets[size_t(tile) + 1]; ++k) {
      const TriangleRecord &r = chunk.binned[k];
      const int bx0 = std::max<int>(r.px0, rect.x0), bx1 = std::min<int>(r.px1, rect.x1);
      const int by0 = std::max<int>(r.py0, rect.y0), by1 = std::min<int>(r.py1, rect.y1);
      const Edge e[3] = {make_edge(r.x[1], r.y[1], r.x[2], r.y[2]), make_edge(r.x[2], r.y[2], r.x[0], r.y[0]),
                         make_edge(r.x[0], r.y[0], r.x[1], r.y[1])};
      // Top-left rule: a sample on a non-top-left edge is outside (E >= 1 instead of E >= 0).
      const int64_t bias[3] = {e[0].top_left ? 0 : 1, e[1].top_left ? 0 : 1, e[2].top_left ? 0 : 1};
      const int64_t sx = sample_coordinate(bx0, sample.x), sy = sample_coordinate(by0, sample.y);
      int64_t row[3];
      for (int i = 0; i < 3; ++i)
        row[i] = e[i].a * sx + e[i].b * sy + e[i].c - bias[i];
      const float inv_area = 1.0f / float(r.area);
      const float dz1 = r.z[1] - r.z[0], dz2 = r.z[2] - r.z[0];
      const auto ref = uint32_t(visited.size());
      visited.emplace_back(&r, &chunk);
      for (int py = by0; py <= by1; ++py) {
        int64_t w0 = row[0], w1 = row[1], w2 = row[2];
        for (int px = bx0; px <= bx1; ++px) {
          if ((w0 | w1 | w2) >= 0) {
            const size_t local = size_t(py - rect.y0) * size_t(tw) + size_t(px - rect.x0);
            const float l1 = float(w1 + bias[1]) * inv_area, l2 = float(w2 + bias[2]) * inv_area;
            covered(local, px, py, r.z[0] + l1 * dz1 + l2 * dz2, r, chunk, ref);
          }
          w0 += e[0].a * kSubpixel;
          w1 += e[1].a * kSubpixel;
          w2 += e[2].a * kSubpixel;
        }
        for (int i = 0; i < 3; ++i)
          row[i] += e[i].b * kSubpixel;
      }
    }
  }
}

} // namespace dsr
