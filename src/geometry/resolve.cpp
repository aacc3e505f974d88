#include "geometry/resolve.hpp"

#include <algorithm>
#include <chrono>
#include <limits>
#include <numeric>

#include "geometry/interpolate.hpp"
#include "util/clock.hpp"

namespace dsr {

void resolve_tile(const SurfaceWriter &writer, const Bins &bins, const TileRect &rect, const float *depth,
                  const uint32_t *winner, const VisitedRecords &visited, GBuffer &gb, float *alpha,
                  GeometryCounters &counters) {
  const auto start = std::chrono::steady_clock::now();
  const int tw = rect.width();
  // What the writer needs of the triangle a pixel sees; neighbouring pixels mostly see the same one.
  uint32_t current = kNoRecord;
  SurfaceTriangle surface;
  InterpolationSetup interpolation;
  bool textured = false;
  for (int py = rect.y0; py <= rect.y1; ++py) {
    const size_t row = size_t(py) * size_t(bins.view.width);
    const uint32_t *refs = winner + size_t(py - rect.y0) * size_t(tw);
    std::copy_n(depth + size_t(py - rect.y0) * size_t(tw), tw, gb.depth.data() + row + size_t(rect.x0));
    for (int px = rect.x0; px <= rect.x1;) {
      if (refs[px - rect.x0] == kNoRecord) {
        int end = px;
        while (end <= rect.x1 && refs[end - rect.x0] == kNoRecord)
          ++end;
        write_sky(writer, row + size_t(px), size_t(end - px), gb);
        px = end;
        continue;
      }
      ++counters.pixels_covered;
      if (refs[px - rect.x0] != current) {
        current = refs[px - rect.x0];
        const auto &[record, chunk] = visited[current];
        const InstanceView &iv = bins.visible[record->instance];
        surface = surface_triangle(writer, iv.scene_index, record->triangle, record->flags & kBackFace);
        interpolation = setup_interpolation(*record, *chunk, writer.sample);
        textured = iv.textured;
      }
      write_surface(writer, surface, interpolate(interpolation, px, py, textured), nullptr, px, py, row + size_t(px),
                    gb, alpha, counters);
      ++px;
    }
  }
  counters.resolve_ns += elapsed_ns(start);
}

void clear_depth_blocks(const Viewport &view, GBuffer &gb) {
  const int block = std::gcd(view.tile, 8);
  if (!gb.layers.contains(Layer::Z) || block < 4) return;
  gb.depth_block = block;
  const size_t blocks = size_t((view.width + block - 1) / block) * size_t((view.height + block - 1) / block);
  gb.depth_block_min.assign(blocks, std::numeric_limits<float>::infinity());
  gb.depth_block_max.assign(blocks, -std::numeric_limits<float>::infinity());
}

} // namespace dsr
