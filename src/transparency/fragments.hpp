// The forward pass's fragments (docs/design.md §7): every sample of every alpha-BLEND triangle in
// front of the opaque depth, rasterized with the geometry pass's rules, kept per pixel in
// compositing order (the ordering modes and the k-layer cut), within a memory budget; and the
// G-buffer of the k-th fragment of every pixel, resolved through the one G-buffer writer.
#pragma once

#include <cstdint>
#include <vector>

#include "dsr/camera.hpp"
#include "dsr/gbuffer.hpp"
#include "dsr/geometry_pass.hpp"
#include "dsr/scene.hpp"
#include "dsr/settings.hpp"
#include "geometry/bins.hpp"
#include "geometry/tile_raster.hpp"

namespace dsr {

// A transparent fragment: the tile-local pixel, window depth, and the triangle (an index into
// the tile's visited records).
struct Fragment {
  uint32_t local;
  float z;
  uint32_t ref;
};

// One tile's transparent fragments: CSR by tile-local pixel, each pixel's list in compositing order.
struct TileFragments {
  VisitedRecords visited;
  std::vector<Fragment> fragments;
  std::vector<uint32_t> offsets;
  uint32_t max_count = 0; // the longest list
  uint64_t dropped = 0;   // beyond the k nearest (TransparencyMode::KLayers)
};

// The fragment lists' memory, kept between renders (with the forward pass's workspace).
struct FragmentBuffers {
  GeometryWorkspace geometry;
  std::vector<TileFragments> tiles;
  std::vector<uint32_t> counts; // fragments per pixel, row-major
};

// Keeps references to scene and camera, which must outlive it. The result is identical for any
// thread count. Memory is bounded by settings.max_fragment_bytes (an Error beyond it).
class TransparentFragments {
public:
  TransparentFragments(const Scene &scene, const Camera &camera, const RasterParams &params,
                       const TransparencySettings &settings, LayerSet layers, const GBuffer &opaque,
                       GeometryCounters &counters, FragmentBuffers &buffers);

  // Fragments per pixel, row-major; and the most at one pixel.
  const std::vector<uint32_t> &counts() const { return buffers_.counts; }
  uint32_t max_count() const { return max_count_; }
  // Fragments kept, and dropped beyond the k nearest (TransparencyMode::KLayers).
  uint64_t fragment_count() const { return fragments_; }
  uint64_t dropped_count() const { return dropped_; }

  // The G-buffer (planes of `layers`) of the k-th fragment of every pixel's list, first
  // composited first; pixels with k or fewer fragments are sky. alpha[pixel] gets the
  // fragment's base-colour alpha there.
  void resolve_layer(uint32_t k, GBuffer &gbuffer, std::vector<float> &alpha, GeometryCounters &counters) const;

private:
  const Scene &scene_;
  const Camera &camera_;
  RasterParams params_;
  LayerSet layers_;
  FragmentBuffers &buffers_;
  Bins bins_;
  uint32_t max_count_ = 0;
  uint64_t fragments_ = 0, dropped_ = 0;
};

} // namespace dsr
