#include "dsr/render.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <optional>

#include "dsr/ambient_occlusion.hpp"
#include "dsr/error.hpp"
#include "dsr/forward_pass.hpp"
#include "dsr/geometry_pass.hpp"
#include "dsr/plane.hpp"
#include "dsr/sampling.hpp"
#include "dsr/scene_info.hpp"
#include "dsr/shadow_maps.hpp"
#include "limits/memory_budget.hpp"
#include "util/clock.hpp"
#include "util/thread_arena.hpp"

namespace dsr {

namespace {

// The lighting stage's counters (of the opaque surfaces or of the forward pass's fragments); its
// shadow-ray time is the "shadows" stage, which overlaps "shading".
void add_lighting_counters(RenderStats &stats, const LightingCounters &c) {
  add_counters(stats, c);
  // The maps' error against the rays, per light (docs/formats.md); the opaque surfaces' only.
  for (size_t l = 0; l < c.shadow_map_error.size(); ++l) {
    const ShadowMapError &e = c.shadow_map_error[l];
    const std::string key = "shadow_map_error." + std::to_string(l) + ".";
    const auto percent = [](uint64_t part, uint64_t whole) {
      return whole ? 100.0 * double(part) / double(whole) : 0.0;
    };
    stats.measures[key + "pairs"] = double(e.pairs);
    stats.measures[key + "visibility_rmse"] = e.pairs ? std::sqrt(e.squared_error / double(e.pairs)) : 0.0;
    stats.measures[key + "acne_percent"] = percent(e.acne, e.ray_lit);
    stats.measures[key + "peter_panning_percent"] = percent(e.peter_panning, e.ray_shadowed);
    stats.measures[key + "light_bleeding_percent"] = percent(e.light_bleeding, e.ray_shadowed);
    if (e.seam_pairs) {
      stats.measures[key + "cascade_seam_pairs"] = double(e.seam_pairs);
      stats.measures[key + "cascade_seam_rmse"] = std::sqrt(e.seam_squared_difference / double(e.seam_pairs));
    }
  }
  if (c.shadow_rays_cast > 0) {
    const double trace_ms = double(c.shadow_trace_ns) * 1e-6;
    stats.stages["shadows"].wall_ms += trace_ms;
    stats.stages["shadows"].cpu_ms += trace_ms;
  }
  stats.run["shading_simd_target"] = shading_simd_target();
}

// The lights, the BVH and the sample-independent state of one render, shared by its samples.
struct RenderContext {
  const Scene &scene;
  const RenderSettings &settings;
  RenderStats &stats;
  std::unique_ptr<RayScene> &rays;
  const Camera &camera;
  const std::vector<Light> &lights;
  bool transparency;
  LayerSet forward_layers;       // the forward pass's fragment layers
  SampledGeometryPass &geometry; // set up once for all the samples
  ForwardPassWorkspace &forward;
  RenderProgress *progress;      // may be null
  const ShadowMaps *shadow_maps; // with ShadowMethod::ShadowMap
};

// The whole pipeline at one sample position: G-buffer, culling, shading, the forward pass.
void render_sample(const RenderContext &ctx, SamplePosition sample, GBuffer &gbuffer, ShadedImage &beauty,
                   std::vector<uint32_t> *transparent_layers) {
  const RenderSettings &settings = ctx.settings;
  RenderStats &stats = ctx.stats;
  GeometryCounters counters;
  {
    StageTimer timer(stats, "geometry");
    ctx.geometry.render(sample, gbuffer, counters);
  }
  LightGrid grid;
  {
    StageTimer timer(stats, "culling");
    grid = cull_lights(gbuffer, ctx.camera, ctx.lights, settings.lighting);
  }
  // The BVH only when a light can cast a shadow on something; kept for the next sample and, in
  // the caller's slot, for the next render of the same scene.
  const bool traced = settings.lighting.shadows == ShadowMethod::RayTraced || settings.lighting.shadow_map_error;
  const bool ao = settings.lighting.ao.method != AoMethod::None;
  const bool traced_ao =
      settings.lighting.ao.method == AoMethod::RayTraced || (ao && settings.lighting.ao.measure_error);
  if (((traced && !ctx.lights.empty()) || traced_ao) && ctx.scene.triangle_count() > 0) {
    const bool transmissive = ctx.transparency && settings.transparency.shadows == TransparentShadows::Transmittance;
    if (ctx.rays && ctx.rays->transmissive_blend() != transmissive) ctx.rays.reset(); // built for other settings
    if (ctx.rays) {
      stats.add("bvh_reused", 1);
    } else {
      StageTimer timer(stats, "bvh");
      RaySceneStats ray_stats;
      ctx.rays = std::make_unique<RayScene>(ctx.scene, ray_stats, transmissive);
      add_counters(stats, ray_stats);
    }
  }
  Occluders shadows = ctx.shadow_maps ? Occluders::shadow_maps(*ctx.shadow_maps, traced ? ctx.rays.get() : nullptr)
                      : settings.lighting.shadows == ShadowMethod::RayTraced ? Occluders(ctx.rays.get())
                                                                             : Occluders();
  if (ao) {
    StageTimer timer(stats, "ao");
    AoCounters ao_counters;
    const AoMethod method = settings.lighting.ao.method;
    if (is_screen_space(method)) {
      screen_space_ao(gbuffer, ctx.camera, settings.lighting.ao, beauty.ao);
      if (settings.lighting.ao.measure_error) {
        Plane<float> traced(gbuffer.pixel_count(), 1.0f);
        if (ctx.rays) ray_traced_ao(*ctx.rays, gbuffer, settings.lighting.ao, traced, ao_counters);
        const AoError e = ao_error(beauty.ao, traced, gbuffer, ctx.camera);
        stats.measures["ao_error.rmse"] = e.rmse;
        if (e.rmse > 0.0) stats.measures["ao_error.psnr_db"] = e.psnr_db; // infinite otherwise
        stats.measures["ao_error.edge_rmse"] = e.edge_rmse;
        stats.measures["ao_error.pixels"] = double(e.pixels);
        stats.measures["ao_error.edge_pixels"] = double(e.edge_pixels);
      }
    } else if (ctx.rays) {
      ray_traced_ao(*ctx.rays, gbuffer, settings.lighting.ao, beauty.ao, ao_counters);
    } else { // nothing to occlude
      size_plane(beauty.ao, gbuffer.pixel_count());
      std::fill(beauty.ao.begin(), beauty.ao.end(), 1.0f);
    }
    add_counters(stats, ao_counters);
    shadows.ambient = &beauty.ao;
  }
  {
    StageTimer timer(stats, "shading");
    LightingCounters lighting;
    if (ctx.progress) {
      ctx.progress->tiles_done = 0;
      ctx.progress->tiles = uint64_t(grid.tiles_x) * uint64_t(grid.tiles_y);
    }
    shade(ctx.scene, gbuffer, ctx.camera, ctx.lights, grid, shadows, settings.lighting, beauty, lighting,
          ctx.progress ? &ctx.progress->tiles_done : nullptr);
    add_lighting_counters(stats, lighting);
    stats.measures["lights_per_tile_avg"] = lighting.lights_per_tile_avg; // the first sample's: it renders last
  }
  if (ctx.transparency) {
    StageTimer timer(stats, "transparency");
    TransparencyCounters transparency;
    composite_transparency(ctx.scene, ctx.camera, settings, ctx.forward_layers, sample, gbuffer, ctx.lights, shadows,
                           beauty, transparent_layers, transparency, &ctx.forward);
    add_counters(stats, transparency);
    stats.measures["transparent_layers_avg"] = transparency.layers_avg; // the first sample's: it renders last
    add_lighting_counters(stats, transparency.lighting);
  }
  add_counters(stats, counters);
}

// The AO settings that combine two fields, checked once a render (each stage checks its own).
void check_ao_combination(const AoSettings &ao) {
  if (ao.blur.method != AoBlur::None && !takes_ao_blur(ao.method))
    throw Error("ao.blur.method", "blurs the ao of method ssao, hbao or hbao-2008 (gtao has its own denoiser)");
  if (ao.multibounce && ao.method == AoMethod::None) throw Error("ao.multibounce", "needs an ao.method");
  if (ao.resolution == AoResolution::Half && !is_screen_space(ao.method))
    throw Error("ao.resolution", "half is for the screen-space methods (gtao, hbao, hbao-2008, ssao)");
}

} // namespace

// The G-buffer's planes, the shaded image and its optional layers, the multi-sample accumulator,
// the forward pass's second G-buffer and image, the geometry pass's per-triangle memory and the BVH's.
RenderLayers render_layers(const Scene &scene, const RenderSettings &settings) {
  const LayerSet shading = lighting_inputs(settings.lighting);
  return {gbuffer_layers_needed(scene, settings.aovs | shading), settings.aovs, gbuffer_layers_needed(scene, shading)};
}

void check_render_memory(const Scene &scene, const RenderSettings &settings, LayerSet layers, uint64_t extra_per_pixel,
                         uint64_t shadow_map_views) {
  const bool transparency = has_transparency(scene);
  uint64_t per_pixel = 4 + 12; // depth, ids
  for (size_t l = 0; l < kLayerCount; ++l)
    if (layers.contains(Layer(l)) && Layer(l) != Layer::Z && Layer(l) != Layer::Id)
      per_pixel += 4 * uint64_t(layer_info(Layer(l)).channel_count);
  per_pixel += 16 + (settings.lighting.split_layers ? 24 : 0) + (settings.lighting.lights_layer ? 4 : 0) +
               (settings.lighting.visibility_layer ? 4 * kMaxVisibilityLights : 0);
  if (settings.spp > 1) per_pixel += 16 + (settings.lighting.split_layers ? 24 : 0);
  if (transparency) per_pixel *= 2;
  const uint64_t triangles = scene.triangle_count();
  const uint64_t per_triangle =
      kBytesPerInstancedTriangle * (settings.lighting.shadows == ShadowMethod::RayTraced ? 2 : 1);
  const uint64_t map_texels = uint64_t(settings.lighting.shadow_map.size) * uint64_t(settings.lighting.shadow_map.size);
  // Depth, and a moment map's channels (float) with the prefilter's intermediate plane: planes,
  // each rounded up to whole huge pages from a megabyte (a 512^2 map takes 2 MB).
  const int moments = moment_count(settings.lighting.shadow_map.filter);
  const uint64_t bytes_per_map = allocation_bytes(size_t(map_texels) * 4) * (1 + (moments ? uint64_t(moments + 1) : 0));
  const uint64_t pixels = uint64_t(std::max(settings.width, 0)) * uint64_t(std::max(settings.height, 0));
  MemoryBudget(settings.max_memory, "settings.max_memory " + format_bytes(settings.max_memory))
      .charge(pixels * (per_pixel + extra_per_pixel) + triangles * per_triangle + shadow_map_views * bytes_per_map,
              scene.file,
              "a " + std::to_string(settings.width) + "x" + std::to_string(settings.height) + " image of " +
                  std::to_string(triangles) + " triangles" +
                  (shadow_map_views ? " with " + std::to_string(shadow_map_views) + " shadow maps" : ""));
}

RenderOutput render(const Scene &scene, const RenderSettings &settings, RenderStats &stats,
                    const RenderResources &resources) {
  check_ao_combination(settings.lighting.ao);
  std::unique_ptr<RayScene> *bvh = resources.bvh;
  RenderProgress *progress = resources.progress;
  ThreadArena arena(settings.threads);
  const int threads = arena.threads();
  const std::vector<SamplePosition> samples = sample_pattern(settings.spp);
  RenderWorkspace own;
  RenderWorkspace &reused = resources.workspace ? *resources.workspace : own;
  RenderOutput out;
  out.gbuffer = std::move(reused.gbuffer);
  out.beauty = std::move(reused.beauty);
  out.sampling = sampling_description(settings.spp, settings.filter);
  out.sample_count = int(samples.size());
  out.first_sample = "(" + std::to_string(samples[0].x / 256.0) + ", " + std::to_string(samples[0].y / 256.0) + ")";
  if (progress) progress->samples = int(samples.size());
  const RenderLayers layers = render_layers(scene, settings);
  arena.execute([&] {
    out.camera = make_camera(scene, settings.camera, settings.width, settings.height);
    out.lights = resolve_lights(scene, out.camera, resources.lights, settings.lights_mode);
    std::unique_ptr<RayScene> local;
    SampleSpan span{256, 256, -1, -1};
    for (const SamplePosition &p : samples)
      span = {std::min(span.x0, p.x), std::min(span.y0, p.y), std::max(span.x1, p.x), std::max(span.y1, p.y)};
    std::optional<SampledGeometryPass> geometry;
    const bool mapped = settings.lighting.shadows == ShadowMethod::ShadowMap;
    {
      StageTimer timer(stats, "geometry");
      // Sky pixels are cleared only in the layers that are written out: shading reads none there.
      check_render_memory(scene, settings, layers.gbuffer, 0,
                          mapped ? shadow_map_view_count(out.lights.lights, settings.lighting.shadow_map) : 0);
      geometry.emplace(scene, out.camera, raster_params(settings), layers.gbuffer, layers.sky_cleared, span,
                       reused.geometry);
    }
    std::optional<ShadowMaps> &shadow_maps = out.shadow_maps;
    if (mapped) { // once for every sample: the maps do not depend on the pixel's sample position
      StageTimer timer(stats, "shadow_maps");
      ShadowMapCounters map_counters;
      shadow_maps =
          render_shadow_maps(scene, out.camera, out.lights.lights, settings.lighting.shadow_map, map_counters);
      add_counters(stats, map_counters);
    }
    const RenderContext ctx{scene,
                            settings,
                            stats,
                            bvh ? *bvh : local,
                            out.camera,
                            out.lights.lights,
                            has_transparency(scene),
                            layers.forward,
                            *geometry,
                            reused.forward,
                            progress,
                            shadow_maps ? &*shadow_maps : nullptr};
    std::vector<uint32_t> *counts = settings.transparency.layers_layer ? &out.transparent_layers : nullptr;
    if (samples.size() == 1) {
      render_sample(ctx, samples[0], out.gbuffer, out.beauty, counts);
      if (progress) progress->samples_done = 1;
      return;
    }
    // Every sample renders into the output's G-buffer and image, the first sample last: its
    // G-buffer is the one written, and one set of planes serves all (fresh pages cost more than
    // filling the AOV planes of the other samples).
    SampleAccumulator accumulator(settings.width, settings.height, settings.filter, settings.lighting.split_layers);
    for (size_t k = 1; k <= samples.size(); ++k) {
      const size_t s = k % samples.size();
      render_sample(ctx, samples[s], out.gbuffer, out.beauty, s == 0 ? counts : nullptr);
      StageTimer timer(stats, "resolve");
      accumulator.add(out.beauty, samples[s]);
      if (progress) progress->samples_done = int(k);
    }
    StageTimer timer(stats, "resolve");
    accumulator.resolve(out.beauty);
  });
  add_counters(stats, scene.counters);
  stats.add("threads", uint64_t(threads));
  stats.add("spp", uint64_t(settings.spp));
  return out;
}

} // namespace dsr
