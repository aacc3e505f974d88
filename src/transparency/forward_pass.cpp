#include "dsr/forward_pass.hpp"

#include <algorithm>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "transparency/fragments.hpp"

namespace dsr {

namespace {

// out = color * alpha + out * (1 - alpha), the glTF BLEND operator, for each (out, color) pair of
// planes, where layer k has a fragment.
void blend_over(const std::vector<std::pair<Plane<float> *, const Plane<float> *>> &planes,
                const std::vector<float> &alpha, const std::vector<uint32_t> &counts, uint32_t k) {
  tbb::parallel_for(tbb::blocked_range<size_t>(0, counts.size(), 4096), [&](const tbb::blocked_range<size_t> &r) {
    for (size_t i = r.begin(); i != r.end(); ++i)
      if (counts[i] > k)
        for (const auto &[out, color] : planes)
          (*out)[i] = (*color)[i] * alpha[i] + (*out)[i] * (1.0f - alpha[i]);
  });
}

} // namespace

struct ForwardPassWorkspace::Buffers {
  FragmentBuffers fragments;
  GBuffer layer;
  std::vector<float> alpha;
  ShadedImage shaded;
};

ForwardPassWorkspace::ForwardPassWorkspace() : buffers_(std::make_unique<Buffers>()) {}
ForwardPassWorkspace::~ForwardPassWorkspace() = default;

bool has_transparency(const Scene &scene) {
  return std::any_of(scene.instances.begin(), scene.instances.end(), [&](const Instance &inst) {
    return scene.material_of(scene.primitives[size_t(inst.primitive)]).alpha_mode == AlphaMode::Blend;
  });
}

void composite_transparency(const Scene &scene, const Camera &camera, const RenderSettings &settings, LayerSet layers,
                            SamplePosition sample, const GBuffer &opaque, const std::vector<Light> &lights,
                            Occluders shadows, ShadedImage &image, std::vector<uint32_t> *counts_out,
                            TransparencyCounters &counters, ForwardPassWorkspace *workspace) {
  ForwardPassWorkspace local;
  ForwardPassWorkspace::Buffers &work = (workspace ? *workspace : local).buffers();
  const TransparentFragments fragments(scene, camera, raster_params(settings, sample), settings.transparency, layers,
                                       opaque, counters.geometry, work.fragments);
  const std::vector<uint32_t> &counts = fragments.counts();
  counters.fragments = fragments.fragment_count();
  counters.fragments_dropped = fragments.dropped_count();
  counters.triangles_submitted = counters.scene_triangles_submitted = counters.geometry.triangles_submitted;
  counters.triangles_binned = counters.geometry.triangles_binned;
  counters.layers_max = fragments.max_count();
  counters.pixels = uint64_t(std::count_if(counts.begin(), counts.end(), [](uint32_t n) { return n > 0; }));
  counters.layers_avg = counters.pixels ? double(counters.fragments) / double(counters.pixels) : 0.0;
  if (counts_out) *counts_out = counts;

  // One layer at a time, first composited first: the k-th fragment of every pixel becomes a
  // G-buffer that the lighting stage culls and shades as it does the opaque one.
  GBuffer &layer = work.layer;
  std::vector<float> &alpha = work.alpha;
  ShadedImage &shaded = work.shaded;
  // The visibility layers (and the maps' error) are the opaque surfaces': not made for fragments.
  LightingSettings layer_lighting = settings.lighting;
  layer_lighting.visibility_layer = layer_lighting.shadow_map_error = false;
  for (uint32_t k = 0; k < fragments.max_count(); ++k) {
    GeometryCounters resolved; // the pass's setup counters again, and this layer's resolve
    fragments.resolve_layer(k, layer, alpha, resolved);
    counters.geometry.nonfinite_replaced += resolved.nonfinite_replaced;
    const LightGrid grid = cull_lights(layer, camera, lights, settings.lighting);
    LightingCounters lighting;
    shade(scene, layer, camera, lights, grid, shadows, layer_lighting, shaded, lighting);
    combine_counters(counters.lighting, lighting);
    counters.lighting.shadow_trace_ns += lighting.shadow_trace_ns;
    // A too, A = alpha + A_behind * (1 - alpha): the shaded layer's A is 1 at its fragments.
    std::vector<std::pair<Plane<float> *, const Plane<float> *>> planes;
    for (size_t c = 0; c < 4; ++c)
      planes.emplace_back(&image.rgba[c], &shaded.rgba[c]);
    if (settings.lighting.split_layers)
      for (size_t c = 0; c < 3; ++c) {
        planes.emplace_back(&image.diffuse[c], &shaded.diffuse[c]);
        planes.emplace_back(&image.specular[c], &shaded.specular[c]);
      }
    blend_over(planes, alpha, counts, k);
  }
  counters.nonfinite_replaced = counters.geometry.nonfinite_replaced;
}

} // namespace dsr
