// A whole render: scene -> geometry pass -> light culling -> shading, with the stats of every stage.
#pragma once

#include <atomic>
#include <memory>

#include <filesystem>
#include <string>
#include <vector>

#include "dsr/camera.hpp"
#include "dsr/forward_pass.hpp"
#include "dsr/gbuffer.hpp"
#include "dsr/geometry_pass.hpp"
#include "dsr/lighting_pass.hpp"
#include "dsr/lights.hpp"
#include "dsr/ray_scene.hpp"
#include "dsr/scene.hpp"
#include "dsr/settings.hpp"
#include "dsr/shadow_maps.hpp"
#include "dsr/stats.hpp"

namespace dsr {

struct RenderOutput {
  Camera camera;
  GBuffer gbuffer;
  LightList lights; // what shaded the image (default_added: the scene and command line had none)
  ShadedImage beauty;
  std::vector<uint32_t> transparent_layers; // fragments composited per pixel, when settings.transparency.layers_layer
  std::string sampling;                     // how pixels were sampled and filtered (sampling_description)
  int sample_count = 1;
  std::string first_sample;              // the first sample's position in the pixel, "(x, y)" in pixels
  std::optional<ShadowMaps> shadow_maps; // with ShadowMethod::ShadowMap: the maps that shaded it
};

// How far a render has come, updated as it runs, for a display on another thread to read.
struct RenderProgress {
  std::atomic<int> samples_done{0}, samples{0};
  std::atomic<uint64_t> tiles_done{0}, tiles{0}; // lighting tiles of the sample pass under way
};

// Memory one render leaves for the next (dsr batch renders many images with one per worker): the
// geometry and forward passes' arrays, and the planes of an output given back after it is written
// (std::move(output.gbuffer), std::move(output.beauty)). A render overwrites every plane it
// uses, so its bytes never depend on what the workspace held; it only skips fresh pages.
struct RenderWorkspace {
  GeometryWorkspace geometry;
  ForwardPassWorkspace forward;
  GBuffer gbuffer;
  ShadedImage beauty;
};

// What a render may use besides the scene and its settings.
struct RenderResources {
  // Lights given beside the scene (a lights or setup file), in world space: added to the scene's
  // or replacing them (settings.lights_mode). Null: the scene's alone.
  const std::vector<Light> *lights = nullptr;
  // The shadow stage uses *bvh when it holds one (built for this same scene) and leaves the one it
  // builds there, so that renders of one scene from several cameras build it once.
  std::unique_ptr<RayScene> *bvh = nullptr;
  RenderProgress *progress = nullptr;   // may be null
  RenderWorkspace *workspace = nullptr; // may be null: the render allocates its own
};

// Runs the pipeline with settings.threads worker threads; adds timings and counters to stats.
// With settings.spp > 1 the pipeline runs once per sample position (sample_pattern; triangle setup
// and binning once for all) and the beauty is the filtered resolve; the G-buffer and the
// lights/layers counts are those of the first sample, and the counters are summed over the samples.
RenderOutput render(const Scene &scene, const RenderSettings &settings, RenderStats &stats,
                    const RenderResources &resources = {});

// The G-buffer layers of a render: decided here alone, once per render, and handed to the stages.
struct RenderLayers {
  LayerSet gbuffer;     // the opaque pass's: the AOVs asked for and what shading reads, where the scene has data
  LayerSet sky_cleared; // the layers whose sky pixels are cleared: those written out (settings.aovs)
  LayerSet forward;     // the forward pass's fragment layers: what shading reads
};
RenderLayers render_layers(const Scene &scene, const RenderSettings &settings);

// Estimates what a render of `scene` with `settings` and `layers` allocates that grows with the
// image or the scene (G-buffer planes, images, accumulator, per-triangle memory, and
// `shadow_map_views` maps of settings.lighting.shadow_map.size^2 texels), plus `extra_per_pixel`
// bytes per pixel a caller adds, and throws dsr::Error naming max_memory when it passes
// settings.max_memory. render() calls it before allocating.
void check_render_memory(const Scene &scene, const RenderSettings &settings, LayerSet layers,
                         uint64_t extra_per_pixel = 0, uint64_t shadow_map_views = 0);

} // namespace dsr
