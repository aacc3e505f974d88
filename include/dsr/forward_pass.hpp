// The forward pass (docs/design.md §7): alpha-BLEND surfaces are kept out of the G-buffer,
// rasterized with the same rules against the opaque depth, shaded with the same lights, shadows
// and BRDF as opaque surfaces (the lighting stage's own functions), and composited over the
// shaded opaque image with the glTF blend, out = color * alpha + behind * (1 - alpha).
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "dsr/camera.hpp"
#include "dsr/gbuffer.hpp"
#include "dsr/geometry_pass.hpp"
#include "dsr/lighting_pass.hpp"
#include "dsr/ray_scene.hpp"
#include "dsr/scene.hpp"
#include "dsr/settings.hpp"

namespace dsr {

// The forward pass's counters (docs/formats.md); its rasterizer's and its shading's in full
// beside them (the shading ones are reported with the opaque surfaces').
#define DSR_TRANSPARENCY_COUNTERS(X)                                                                                   \
  X(fragments, "transparent_fragments", Sum)                 /* composited */                                          \
  X(fragments_dropped, "transparent_fragments_dropped", Sum) /* beyond the k nearest (k-layers mode) */                \
  X(pixels, "transparent_pixels", Sum)                       /* pixels with at least one fragment */                   \
  X(layers_max, "transparent_layers_max", Max)               /* the most fragments composited at one pixel */          \
  X(triangles_submitted, "transparent_triangles_submitted", Sum)                                                       \
  X(triangles_binned, "transparent_triangles_binned", Sum)                                                             \
  X(scene_triangles_submitted, "triangles_submitted", Sum) /* the BLEND share of the scene's submitted triangles */    \
  X(nonfinite_replaced, "nonfinite_replaced", Sum)         /* by the forward pass's G-buffer writer */

struct TransparencyCounters {
  DSR_COUNTERS(TransparencyCounters, DSR_TRANSPARENCY_COUNTERS)
  double layers_avg = 0.0;   // fragments per pixel, over the pixels that have any
  GeometryCounters geometry; // the forward pass's rasterizer
  LightingCounters lighting; // shading the fragments (summed over layers)
};

// The forward pass's memory, kept between the samples of a render (or between renders): the
// rasterizer's workspace and fragment lists, the G-buffer of one layer and its shaded image.
class ForwardPassWorkspace {
public:
  ForwardPassWorkspace();
  ~ForwardPassWorkspace();
  ForwardPassWorkspace(const ForwardPassWorkspace &) = delete;
  ForwardPassWorkspace &operator=(const ForwardPassWorkspace &) = delete;
  struct Buffers;
  Buffers &buffers() { return *buffers_; }

private:
  std::unique_ptr<Buffers> buffers_;
};

// True when some instance of `scene` is alpha BLEND (the forward pass has work).
bool has_transparency(const Scene &scene);

// Composites every transparent fragment in front of `opaque` (rendered at sample position
// `sample`; each fragment's G-buffer has `layers`, what shading reads) over `image` (the shaded opaque surfaces; A
// becomes the composited coverage), in the order settings.transparency.mode gives; `counts` (optional) gets the number
// of fragments composited per pixel.
void composite_transparency(const Scene &scene, const Camera &camera, const RenderSettings &settings, LayerSet layers,
                            SamplePosition sample, const GBuffer &opaque, const std::vector<Light> &lights,
                            Occluders shadows, ShadedImage &image, std::vector<uint32_t> *counts,
                            TransparencyCounters &counters, ForwardPassWorkspace *workspace = nullptr);

} // namespace dsr
