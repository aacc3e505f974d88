// The geometry pass: Scene + Camera -> G-buffer, through the conformant tile rasterizer of
// docs/design.md §3 (clipping, 8-bit sub-pixel snapping, top-left rule, float32 depth).
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "dsr/camera.hpp"
#include "dsr/counters.hpp"
#include "dsr/gbuffer.hpp"
#include "dsr/scene.hpp"
#include "dsr/settings.hpp"

namespace dsr {

// The geometry pass's counters (docs/formats.md): the triangles' fates in setup, the samples'
// in rasterization, what the G-buffer writer replaced, and where the time goes (thread time of
// setup, rasterization and resolve).
#define DSR_GEOMETRY_COUNTERS(X)                                                                                       \
  X(instances_total, "instances_total", Sum)                                                                           \
  X(instances_culled, "instances_culled", Sum) /* world bounds outside the view frustum */                             \
  X(triangles_submitted, "triangles_submitted", Sum)                                                                   \
  X(triangles_culled, "triangles_culled", Sum) /* in culled instances, back faces, or outside the view */              \
  X(triangles_backface, "triangles_backface", Sum)                                                                     \
  X(triangles_outside, "triangles_outside", Sum)       /* rejected or clipped away entirely */                         \
  X(triangles_clipped, "triangles_clipped", Sum)       /* needed clipping (near, far or guard band) */                 \
  X(triangles_degenerate, "triangles_degenerate", Sum) /* zero area after snapping */                                  \
  X(triangles_no_sample, "triangles_no_sample", Sum)   /* bounding box holds no sample position */                     \
  X(triangles_nonfinite, "triangles_nonfinite", Sum)   /* a vertex is NaN or infinite in clip space */                 \
  X(triangles_binned, "triangles_binned", Sum)                                                                         \
  X(pixels_covered, "pixels_covered", Sum)                                                                             \
  X(samples_alpha_discarded, "samples_alpha_discarded", Sum)     /* alpha MASK */                                      \
  X(blend_primitives_deferred, "blend_primitives_deferred", Sum) /* alpha BLEND instances, left to the forward pass */ \
  X(nonfinite_replaced, "nonfinite_replaced", Sum)                                                                     \
  /* shading normals of zero length or not finite, replaced by the geometric normal */                                 \
  X(normals_replaced, "normals_replaced", Sum)                                                                         \
  X(setup_ns, "geometry_setup_ms", NsAsMs)                                                                             \
  X(raster_ns, "geometry_raster_thread_ms", NsAsMs)                                                                    \
  X(resolve_ns, "geometry_resolve_thread_ms", NsAsMs)

struct GeometryCounters {
  DSR_COUNTERS(GeometryCounters, DSR_GEOMETRY_COUNTERS)
};

// A sample position in 1/256 pixel from the pixel's top-left corner (window space, y down).
struct SamplePosition {
  int x = 128, y = 128;
};

// The box of sample positions a pass serves, in 1/256 pixel from the pixel's top-left corner.
struct SampleSpan {
  int x0 = 128, y0 = 128, x1 = 128, y1 = 128;
  static SampleSpan of(SamplePosition p) { return {p.x, p.y, p.x, p.y}; }
};

// What the rasterizer needs to know of a render.
struct RasterParams {
  int width = 1280, height = 720; // pixels, 1..16384
  int raster_tile = 32;           // pixels per side of a bin tile, 4..256
  GBufferFormat gbuffer_format;
  int anisotropy = 1;    // texture filtering's maximum anisotropy (1: isotropic)
  SamplePosition sample; // where each pixel is sampled
  // Rasterizer state: back faces of single-sided materials culled (D3D11_CULL_BACK) or every
  // triangle drawn (D3D11_CULL_NONE, what dsr's shadow maps use: a ray is stopped by either face);
  // the depth bias added to each sample's depth.
  bool cull_back_faces = true;
  DepthBias depth_bias;
};

// The rasterizer's parameters of a render with `settings`, sampled at `sample`.
RasterParams raster_params(const RenderSettings &settings, SamplePosition sample = {});

// The geometry pass's working memory (clip-space vertices, triangle records, tile bins), kept
// between renders so that rendering many frames does not allocate and page-fault it again.
// One workspace serves one render at a time.
class GeometryWorkspace {
public:
  GeometryWorkspace();
  ~GeometryWorkspace();
  GeometryWorkspace(const GeometryWorkspace &) = delete;
  GeometryWorkspace &operator=(const GeometryWorkspace &) = delete;
  struct Buffers;
  Buffers &buffers() { return *buffers_; }

private:
  std::unique_ptr<Buffers> buffers_;
};

// Rasterizes every opaque and alpha-MASK instance of `scene` into `gbuffer` (reallocated to
// the parameters' size and `layers`; its storage is reused when it already has them). Uses the
// calling thread's TBB arena; the output is identical for any thread count. Without a
// workspace, one is made for this call. Sky pixels get the clear value in the planes of
// `sky_layers` (and always in Z and the ids, which say where the sky is); the other planes are
// left unwritten there, which saves clearing memory nothing reads (gbuffer.sky_cleared says which).
void render_gbuffer(const Scene &scene, const Camera &camera, const RasterParams &params, LayerSet layers,
                    GBuffer &gbuffer, GeometryCounters &counters, GeometryWorkspace *workspace = nullptr,
                    LayerSet sky_layers = LayerSet::all());

// The depth-only pass: the window depth (row-major, `params` size) of the nearest opaque or
// alpha-MASK surface at each pixel's sample, with the rasterizer's rules, stored and tested in
// `format` (the stored value as a float: q / (2^n - 1) for the UNORM formats); the clear depth
// (1, or 0 with reversed Z) where nothing is drawn; params.depth_bias applied with `format`'s r.
// What a shadow map renders from a light's view.
void render_depth(const Scene &scene, const Camera &camera, const RasterParams &params, DepthFormat format,
                  Plane<float> &depth, GeometryCounters &counters, GeometryWorkspace *workspace = nullptr);

// The geometry pass of a multi-sample render: triangle setup and binning once (with pixel bounds
// that hold every position of `span`), then one rasterization per sample position. Each G-buffer
// is the one render_gbuffer() makes at that position. Keeps references to its arguments.
class SampledGeometryPass {
public:
  SampledGeometryPass(const Scene &scene, const Camera &camera, const RasterParams &params, LayerSet layers,
                      LayerSet sky_layers, SampleSpan span, GeometryWorkspace &workspace);
  ~SampledGeometryPass();
  SampledGeometryPass(const SampledGeometryPass &) = delete;
  SampledGeometryPass &operator=(const SampledGeometryPass &) = delete;
  void render(SamplePosition sample, GBuffer &gbuffer, GeometryCounters &counters);

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

} // namespace dsr
