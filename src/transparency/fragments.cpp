#include "transparency/fragments.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <numeric>
#include <string>

#include "dsr/error.hpp"
#include "geometry/resolve.hpp"
#include "geometry/setup.hpp"
#include "util/clock.hpp"

namespace dsr {

namespace {

// The fragments of all tiles, counted while they are made (a block at a time), so that no tile
// allocates much past the limit before it is checked.
struct FragmentBudget {
  uint64_t limit; // fragments
  uint64_t bytes;
  std::atomic<uint64_t> used{0};
  static constexpr uint64_t kBlock = 1 << 16;

  void take(uint64_t count) {
    if (used.fetch_add(count) + count > limit)
      throw Error("transparency",
                  "the transparent fragments of this render need more than the " + std::to_string(bytes >> 20) +
                      " MiB allowed (transparency.max_fragment_bytes); raise it, or lower the image size");
  }
};

// Sorts each pixel's fragments into compositing order, first composited first: the farthest
// fragment (Exact, KLayers) or the object drawn first (SortedByObject); the stable sort keeps
// submission order among equals.
void order_fragments(TileFragments &out, TransparencyMode mode, bool reversed_z, const Bins &bins) {
  auto farther = [reversed_z](float a, float b) { return reversed_z ? a < b : a > b; };
  if (mode == TransparencyMode::SortedByObject)
    std::stable_sort(out.fragments.begin(), out.fragments.end(), [&](const Fragment &a, const Fragment &b) {
      if (a.local != b.local) return a.local < b.local;
      return bins.object_rank[out.visited[a.ref].first->instance] <
             bins.object_rank[out.visited[b.ref].first->instance];
    });
  else
    std::stable_sort(out.fragments.begin(), out.fragments.end(), [&](const Fragment &a, const Fragment &b) {
      return a.local != b.local ? a.local < b.local : farther(a.z, b.z);
    });
}

// The k-layer cut (a k-buffer): keeps the k nearest fragments of each pixel, the end of its list;
// `offsets` holds each pixel's count at index pixel + 1 (not yet summed).
void keep_nearest(TileFragments &out, int k_layers, size_t pixels) {
  const auto k = uint32_t(std::max(k_layers, 0));
  size_t kept = 0, read = 0;
  for (size_t p = 0; p < pixels; ++p) {
    const uint32_t n = out.offsets[p + 1];
    const uint32_t skip = n > k ? n - k : 0;
    out.dropped += skip;
    for (uint32_t i = skip; i < n; ++i)
      out.fragments[kept++] = out.fragments[read + i];
    read += n;
    out.offsets[p + 1] = n - skip;
  }
  out.fragments.resize(kept);
}

// One tile's fragments: every BLEND sample in front of `opaque_depth` (window depth, row-major),
// in compositing order, within the budget.
void collect_tile(const Bins &bins, int tile, SamplePosition sample, bool reversed_z, const Plane<float> &opaque_depth,
                  const TransparencySettings &settings, FragmentBudget &budget, TileFragments &out,
                  GeometryCounters &counters) {
  const auto start = std::chrono::steady_clock::now();
  const TileRect rect = bins.view.tile_rect(tile);
  out.visited.clear();
  out.fragments.clear();
  out.dropped = 0;
  rasterize_tile(bins, tile, rect, sample, out.visited,
                 [&](size_t local, int px, int py, float z, const TriangleRecord &, const Chunk &, uint32_t ref) {
                   const float opaque = opaque_depth[size_t(py) * size_t(bins.view.width) + size_t(px)];
                   if (!(reversed_z ? z > opaque : z < opaque)) return;
                   out.fragments.push_back({uint32_t(local), z, ref});
                   if (out.fragments.size() % FragmentBudget::kBlock == 0) budget.take(FragmentBudget::kBlock);
                 });
  budget.take(out.fragments.size() % FragmentBudget::kBlock);
  order_fragments(out, settings.mode, reversed_z, bins);
  out.offsets.assign(rect.count() + 1, 0);
  for (const Fragment &f : out.fragments)
    ++out.offsets[f.local + 1];
  if (settings.mode == TransparencyMode::KLayers) keep_nearest(out, settings.k_layers, rect.count());
  out.max_count = *std::max_element(out.offsets.begin(), out.offsets.end());
  std::partial_sum(out.offsets.begin(), out.offsets.end(), out.offsets.begin());
  counters.raster_ns += elapsed_ns(start);
}

} // namespace

TransparentFragments::TransparentFragments(const Scene &scene, const Camera &camera, const RasterParams &params,
                                           const TransparencySettings &settings, LayerSet layers, const GBuffer &opaque,
                                           GeometryCounters &counters, FragmentBuffers &buffers)
    : scene_(scene), camera_(camera), params_(params), layers_(layers), buffers_(buffers),
      bins_(setup_triangles(scene, camera, params, PassKind::Blend, SampleSpan::of(params.sample),
                            buffers.geometry.buffers())) {
  std::vector<TileFragments> &tiles = buffers_.tiles;
  tiles.resize(size_t(bins_.view.tile_count()));
  std::vector<GeometryCounters> tile_counters(size_t(bins_.view.tile_count()));
  FragmentBudget budget{settings.max_fragment_bytes / sizeof(Fragment), settings.max_fragment_bytes};
  for_each_tile_parallel(bins_.view, [&](int t) {
    collect_tile(bins_, t, params.sample, camera.reversed_z, opaque.depth, settings, budget, tiles[size_t(t)],
                 tile_counters[size_t(t)]);
  });
  counters = pass_counters(bins_, tile_counters);
  buffers_.counts.assign(size_t(params.width) * size_t(params.height), 0);
  for (size_t t = 0; t < tiles.size(); ++t) {
    const TileRect rect = bins_.view.tile_rect(int(t));
    const int tw = rect.width();
    const std::vector<uint32_t> &offsets = tiles[t].offsets;
    fragments_ += tiles[t].fragments.size();
    dropped_ += tiles[t].dropped;
    for (size_t p = 0; p + 1 < offsets.size(); ++p) {
      const uint32_t n = offsets[p + 1] - offsets[p];
      buffers_.counts[size_t(rect.y0 + int(p) / tw) * size_t(params.width) + size_t(rect.x0 + int(p) % tw)] = n;
      max_count_ = std::max(max_count_, n);
    }
  }
}

void TransparentFragments::resolve_layer(uint32_t k, GBuffer &gb, std::vector<float> &alpha,
                                         GeometryCounters &counters) const {
  const SurfaceWriter writer(scene_, camera_, layers_, params_.gbuffer_format, params_.anisotropy, params_.width,
                             params_.height, params_.sample, LayerSet{Layer::Z} & layers_);
  gb.allocate(params_.width, params_.height, layers_, camera_.reversed_z);
  gb.sky_cleared = (LayerSet{Layer::Z} & layers_) | LayerSet{Layer::Id};
  clear_depth_blocks(bins_.view, gb);
  alpha.resize(gb.pixel_count());
  const float clear_depth = camera_.reversed_z ? 0.0f : 1.0f;
  std::vector<GeometryCounters> tile_counters(size_t(bins_.view.tile_count()));
  for_each_tile_parallel(bins_.view, [&](int t) {
    const TileFragments &tile = buffers_.tiles[size_t(t)];
    // Without a fragment at layer k - 1 either, the tile was cleared then and is still clear.
    if (k > 0 && tile.max_count < k) return;
    const TileRect rect = bins_.view.tile_rect(t);
    std::vector<float> depth(rect.count(), clear_depth);
    std::vector<uint32_t> winner(rect.count(), kNoRecord);
    for (size_t p = 0; p < rect.count(); ++p)
      if (tile.offsets[p + 1] - tile.offsets[p] > k) {
        const Fragment &f = tile.fragments[tile.offsets[p] + k];
        depth[p] = f.z;
        winner[p] = f.ref;
      }
    resolve_tile(writer, bins_, rect, depth.data(), winner.data(), tile.visited, gb, alpha.data(),
                 tile_counters[size_t(t)]);
  });
  counters = pass_counters(bins_, tile_counters);
}

} // namespace dsr
