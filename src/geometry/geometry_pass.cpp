// The geometry pass: triangle setup and binning once (setup.cpp), then per sample position each
// tile rasterized (tile_raster.hpp) with the depth and alpha tests, and resolved into the
// G-buffer (resolve.cpp); and the depth-only pass of the same rasterizer.
#include "dsr/geometry_pass.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>
#include <stdexcept>

#include "geometry/bins.hpp"
#include "geometry/interpolate.hpp"
#include "geometry/resolve.hpp"
#include "geometry/setup.hpp"
#include "geometry/tile_raster.hpp"
#include "util/clock.hpp"

namespace dsr {

RasterParams raster_params(const RenderSettings &settings, SamplePosition sample) {
  RasterParams params;
  params.width = settings.width;
  params.height = settings.height;
  params.raster_tile = settings.raster_tile;
  params.gbuffer_format = settings.gbuffer_format;
  params.anisotropy = settings.anisotropy;
  params.sample = sample;
  return params;
}

GeometryWorkspace::GeometryWorkspace() : buffers_(std::make_unique<Buffers>()) {}
GeometryWorkspace::~GeometryWorkspace() = default;

namespace {

float clear_depth(const Camera &camera) { return camera.reversed_z ? 0.0f : 1.0f; }

// The depth test: nearer than what the buffer holds (GREATER with reversed Z, LESS otherwise).
bool nearer(bool reversed_z, float z, float stored) { return reversed_z ? z > stored : z < stored; }

// One tile's nearest surface at each sample: its window depth and the triangle (an index into
// `visited`, kNoRecord for none), after the depth test and the alpha-MASK test; `stored` maps
// the interpolated depth (and its triangle) to what the depth buffer holds. Counts the samples of every triangle
// into `coverage` (image-wide, optional).
template <typename Store>
void nearest_surfaces(const Scene &scene, const Camera &camera, const Bins &bins, int tile, const TileRect &rect,
                      SamplePosition sample, int anisotropy, std::vector<float> &depth, std::vector<uint32_t> &winner,
                      VisitedRecords &visited, uint32_t *coverage, GeometryCounters &counters, Store stored) {
  const bool reversed = camera.reversed_z;
  depth.assign(rect.count(), clear_depth(camera));
  winner.assign(rect.count(), kNoRecord);
  if (coverage)
    for (int py = rect.y0; py <= rect.y1; ++py)
      std::fill_n(coverage + size_t(py) * size_t(bins.view.width) + size_t(rect.x0), rect.width(), 0u);
  rasterize_tile(bins, tile, rect, sample, visited,
                 [&](size_t local, int px, int py, float z, const TriangleRecord &r, const Chunk &chunk, uint32_t ref) {
                   if (coverage) ++coverage[size_t(py) * size_t(bins.view.width) + size_t(px)];
                   const float zs = stored(z, r);
                   if (!nearer(reversed, zs, depth[local])) return;
                   if ((r.flags & kAlphaMask) &&
                       !alpha_mask_passes(scene, bins, r, chunk, sample, px, py, anisotropy)) {
                     ++counters.samples_alpha_discarded;
                     return;
                   }
                   depth[local] = zs;
                   winner[local] = ref;
                 });
}

// What a depth buffer of `format` stores for window depth z in [0, 1].
float stored_depth(DepthFormat format, float z) {
  constexpr double kUnorm16Max = 65535.0, kUnorm24Max = 16777215.0; // 2^n - 1
  switch (format) {
  case DepthFormat::Float32: return z;
  case DepthFormat::Unorm16: return float(std::nearbyint(double(z) * kUnorm16Max) / kUnorm16Max);
  case DepthFormat::Unorm24: return float(std::nearbyint(double(z) * kUnorm24Max) / kUnorm24Max);
  }
  return z;
}

// Direct3D's depth bias of one triangle in a `format` buffer (DepthBias in settings.hpp: D3D11
// functional spec §15.10), in double, rounded once to float.
float triangle_depth_bias(const TriangleRecord &r, DepthFormat format, const DepthBias &bias) {
  constexpr int kFloat32MantissaBits = 23;
  double unit = 0.0; // r: the format's least resolvable depth difference
  switch (format) {
  case DepthFormat::Unorm16: unit = 1.0 / 65535.0; break;
  case DepthFormat::Unorm24: unit = 1.0 / 16777215.0; break;
  case DepthFormat::Float32: {
    const float max_z = std::max({r.z[0], r.z[1], r.z[2]});
    unit = max_z > 0.0f ? std::ldexp(1.0, std::ilogb(max_z) - kFloat32MantissaBits) : 0.0;
  } break;
  }
  // The plane z = a x + b y of the triangle, x and y in pixels.
  const double x1 = double(r.x[1] - r.x[0]) / kSubpixel, y1 = double(r.y[1] - r.y[0]) / kSubpixel;
  const double x2 = double(r.x[2] - r.x[0]) / kSubpixel, y2 = double(r.y[2] - r.y[0]) / kSubpixel;
  const double z1 = double(r.z[1]) - r.z[0], z2 = double(r.z[2]) - r.z[0];
  const double det = x1 * y2 - x2 * y1; // not 0: degenerate triangles are not binned
  const double max_slope = std::max(std::abs((z1 * y2 - z2 * y1) / det), std::abs((x1 * z2 - x2 * z1) / det));
  double b = double(bias.constant) * unit + double(bias.slope_scaled) * max_slope;
  if (bias.clamp > 0.0f) b = std::min(b, double(bias.clamp));
  if (bias.clamp < 0.0f) b = std::max(b, double(bias.clamp));
  return float(b);
}

bool has_bias(const DepthBias &b) { return b.constant != 0.0f || b.slope_scaled != 0.0f; }

// The depth a sample of triangle r tests and stores: biased (then clamped to [0, 1], the viewport's
// depth range) when the pass has a bias, and rounded to `format`. The bias is the triangle's: it is
// worked out once for the consecutive samples of one triangle (a tile rasterizes a triangle's
// samples together), not per sample.
auto depth_store(const RasterParams &params, DepthFormat format) {
  return [bias = params.depth_bias, biased = has_bias(params.depth_bias), format,
          last = static_cast<const TriangleRecord *>(nullptr),
          last_bias = 0.0f](float z, const TriangleRecord &r) mutable {
    if (biased) {
      if (&r != last) {
        last = &r;
        last_bias = triangle_depth_bias(r, format, bias);
      }
      z = std::clamp(z + last_bias, 0.0f, 1.0f);
    }
    return stored_depth(format, z);
  };
}

// The opaque pass at one sample position, from bins set up for its span.
void rasterize_gbuffer(const Scene &scene, const Camera &camera, const RasterParams &params, const Bins &bins,
                       LayerSet layers, LayerSet sky_layers, GBuffer &gb, GeometryCounters &counters) {
  if (params.sample.x < bins.span.x0 || params.sample.x > bins.span.x1 || params.sample.y < bins.span.y0 ||
      params.sample.y > bins.span.y1)
    throw std::logic_error("geometry pass: a sample position outside the span it was set up for");
  const LayerSet sky = (sky_layers | LayerSet{Layer::Z}) & layers;
  const SurfaceWriter writer(scene, camera, layers, params.gbuffer_format, params.anisotropy, params.width,
                             params.height, params.sample, sky);
  gb.allocate(params.width, params.height, layers, camera.reversed_z);
  gb.sky_cleared = sky | (layers & LayerSet{Layer::Id, Layer::Coverage});
  clear_depth_blocks(bins.view, gb);
  uint32_t *coverage = layers.contains(Layer::Coverage) ? gb.coverage.data() : nullptr;
  std::vector<GeometryCounters> tile_counters(size_t(bins.view.tile_count()));
  for_each_tile_parallel(bins.view, [&](int t) {
    const auto start = std::chrono::steady_clock::now();
    GeometryCounters &c = tile_counters[size_t(t)];
    const TileRect rect = bins.view.tile_rect(t);
    std::vector<float> depth;
    std::vector<uint32_t> winner;
    VisitedRecords visited;
    nearest_surfaces(scene, camera, bins, t, rect, params.sample, params.anisotropy, depth, winner, visited, coverage,
                     c, depth_store(params, DepthFormat::Float32));
    c.raster_ns += elapsed_ns(start);
    resolve_tile(writer, bins, rect, depth.data(), winner.data(), visited, gb, nullptr, c);
  });
  counters = pass_counters(bins, tile_counters);
}

} // namespace

struct SampledGeometryPass::Impl {
  const Scene &scene;
  const Camera &camera;
  RasterParams params;
  LayerSet layers, sky_layers;
  Bins bins;
};

SampledGeometryPass::SampledGeometryPass(const Scene &scene, const Camera &camera, const RasterParams &params,
                                         LayerSet layers, LayerSet sky_layers, SampleSpan span,
                                         GeometryWorkspace &workspace)
    : impl_(std::make_unique<Impl>(
          Impl{scene, camera, params, layers, sky_layers,
               setup_triangles(scene, camera, params, PassKind::Opaque, span, workspace.buffers())})) {}

SampledGeometryPass::~SampledGeometryPass() = default;

void SampledGeometryPass::render(SamplePosition sample, GBuffer &gbuffer, GeometryCounters &counters) {
  Impl &im = *impl_;
  RasterParams at = im.params;
  at.sample = sample;
  rasterize_gbuffer(im.scene, im.camera, at, im.bins, im.layers, im.sky_layers, gbuffer, counters);
  im.bins.counters.setup_ns = 0; // the setup is timed once, with the first sample
}

void render_gbuffer(const Scene &scene, const Camera &camera, const RasterParams &params, LayerSet layers,
                    GBuffer &gbuffer, GeometryCounters &counters, GeometryWorkspace *workspace, LayerSet sky_layers) {
  GeometryWorkspace local;
  const Bins bins = setup_triangles(scene, camera, params, PassKind::Opaque, SampleSpan::of(params.sample),
                                    (workspace ? *workspace : local).buffers());
  rasterize_gbuffer(scene, camera, params, bins, layers, sky_layers, gbuffer, counters);
}

void render_depth(const Scene &scene, const Camera &camera, const RasterParams &params, DepthFormat format,
                  Plane<float> &depth, GeometryCounters &counters, GeometryWorkspace *workspace) {
  GeometryWorkspace local;
  const Bins bins = setup_triangles(scene, camera, params, PassKind::Opaque, SampleSpan::of(params.sample),
                                    (workspace ? *workspace : local).buffers());
  size_plane(depth, size_t(params.width) * size_t(params.height));
  std::vector<GeometryCounters> tile_counters(size_t(bins.view.tile_count()));
  for_each_tile_parallel(bins.view, [&](int t) {
    const auto start = std::chrono::steady_clock::now();
    const TileRect rect = bins.view.tile_rect(t);
    std::vector<float> tile_depth;
    std::vector<uint32_t> winner;
    VisitedRecords visited;
    GeometryCounters &c = tile_counters[size_t(t)];
    nearest_surfaces(scene, camera, bins, t, rect, params.sample, params.anisotropy, tile_depth, winner, visited,
                     nullptr, c, depth_store(params, format));
    for (int py = rect.y0; py <= rect.y1; ++py)
      std::copy_n(tile_depth.data() + size_t(py - rect.y0) * size_t(rect.width()), rect.width(),
                  depth.data() + size_t(py) * size_t(params.width) + size_t(rect.x0));
    for (uint32_t w : winner)
      c.pixels_covered += w != kNoRecord;
    c.raster_ns += elapsed_ns(start);
  });
  counters = pass_counters(bins, tile_counters);
}

} // namespace dsr
