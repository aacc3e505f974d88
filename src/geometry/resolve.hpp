// The G-buffer resolve of a tile: the surface each pixel sees, after rasterization, into the
// G-buffer through the one writer (src/surface/surface_writer.hpp).
#pragma once

#include <cstdint>

#include "dsr/gbuffer.hpp"
#include "geometry/bins.hpp"
#include "geometry/tile_raster.hpp"
#include "surface/surface_writer.hpp"

namespace dsr {

// Writes the G-buffer pixels of tile `rect` from the surface each pixel sees (winner, an index
// into `visited`, or kNoRecord for sky) at window depth `depth` (both tile-local, row-major);
// `alpha` (optional) gets the base-colour alpha. Each pixel is written once: runs of sky pixels
// get the clear values.
void resolve_tile(const SurfaceWriter &writer, const Bins &bins, const TileRect &rect, const float *depth,
                  const uint32_t *winner, const VisitedRecords &visited, GBuffer &gbuffer, float *alpha,
                  GeometryCounters &counters);

// Sets up the G-buffer's depth-block bounds for `view`: blocks of 8 pixels, or 4 for raster tiles
// of 4 (mod 8), so that each block lies in one tile and only its tile's thread writes it. Tiles
// of other sizes, or a G-buffer without Z, record no bounds.
void clear_depth_blocks(const Viewport &view, GBuffer &gbuffer);

} // namespace dsr
