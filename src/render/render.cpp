#include "dsr/render.hpp"

#include <memory>

#include <thread>

#include <tbb/task_arena.h>

#include "dsr/geometry_pass.hpp"

namespace dsr {

namespace {

void add_geometry_counters(RenderStats &stats, const GeometryCounters &c) {
  stats.add("instances_total", c.instances_total);
  stats.add("instances_culled", c.instances_culled);
  stats.add("triangles_submitted", c.triangles_submitted);
  stats.add("triangles_culled", c.triangles_culled);
  stats.add("triangles_backface", c.triangles_backface);
  stats.add("triangles_outside", c.triangles_outside);
  stats.add("triangles_clipped", c.triangles_clipped);
  stats.add("triangles_degenerate", c.triangles_degenerate);
  stats.add("triangles_no_sample", c.triangles_no_sample);
  stats.add("triangles_nonfinite", c.triangles_nonfinite);
  stats.add("triangles_binned", c.triangles_binned);
  stats.add("pixels_covered", c.pixels_covered);
  stats.add("samples_alpha_discarded", c.samples_alpha_discarded);
  stats.add("blend_primitives_deferred", c.blend_primitives_deferred);
  stats.add("nonfinite_replaced", c.nonfinite_replaced);
}

void add_load_counters(RenderStats &stats, const LoadCounters &c) {
  stats.add("point_primitives_skipped", c.point_primitives_skipped);
  stats.add("line_primitives_skipped", c.line_primitives_skipped);
  stats.add("nonfinite_triangles_dropped", c.nonfinite_triangles_dropped);
  stats.add("normal_maps_without_tangents", c.normal_maps_without_tangents);
  stats.add("tangents_generated", c.tangents_generated);
}

void add_lighting_counters(RenderStats &stats, const LightingCounters &c) {
  stats.add("lights_total", c.lights_total);
  stats.measures["lights_per_tile_avg"] = c.lights_per_tile_avg;
  stats.add("lights_per_tile_max", c.lights_per_tile_max);
  stats.add("pixels_shaded", c.pixels_shaded);
  stats.add("pixel_light_evaluations", c.pixel_light_evaluations);
  stats.add("nonfinite_replaced", c.nonfinite_replaced);
  stats.add("shadow_rays_cast", c.shadow_rays);
  stats.add("shadow_rays_skipped", c.shadow_pairs_unreached + c.shadow_pairs_culled);
  stats.add("shadow_rays_occluded", c.shadow_rays_occluded);
  stats.add("shadow_rays_skipped_unreached", c.shadow_pairs_unreached);
  stats.add("shadow_rays_skipped_culled", c.shadow_pairs_culled);
  if (c.shadow_rays > 0) {
    // Shadow rays are traced inside the shading stage, tile by tile: the "shadows" stage is the time
    // inside Embree's occlusion calls, summed over threads, and overlaps "shading".
    const double trace_ms = double(c.shadow_trace_ns) * 1e-6;
    stats.stages["shadows"] = {trace_ms, trace_ms};
  }
  stats.run["shading_simd_target"] = shading_simd_target();
}

} // namespace

RenderOutput render(const Scene &scene, const RenderSettings &settings, RenderStats &stats,
                    std::unique_ptr<RayScene> *bvh) {
  const int threads = settings.threads > 0 ? settings.threads : int(std::thread::hardware_concurrency());
  tbb::task_arena arena(std::max(threads, 1));
  RenderOutput out;
  arena.execute([&] {
    out.camera = make_camera(scene, settings.camera, settings.width, settings.height);
    GeometryCounters counters;
    {
      StageTimer timer(stats, "geometry");
      const LayerSet layers = gbuffer_layers_needed(scene, settings.aovs | lighting_inputs(settings.lighting));
      // Sky pixels are cleared only in the layers that are written out: shading reads none there.
      render_gbuffer(scene, out.camera, settings, layers, out.gbuffer, counters, nullptr, settings.aovs);
    }
    out.lights = resolve_lights(scene, out.camera, settings.lights_file ? &*settings.lights_file : nullptr,
                                settings.lights_mode);
    LightGrid grid;
    {
      StageTimer timer(stats, "culling");
      grid = cull_lights(out.gbuffer, out.camera, out.lights.lights, settings.lighting);
    }
    // The BVH only when a light can cast a shadow on something; kept in *bvh for the next render
    // of the same scene when the caller passes one.
    std::unique_ptr<RayScene> local;
    std::unique_ptr<RayScene> &rays = bvh ? *bvh : local;
    if (settings.lighting.shadows && !out.lights.lights.empty() && scene.triangle_count() > 0) {
      if (rays) {
        stats.add("bvh_reused", 1);
      } else {
        StageTimer timer(stats, "bvh");
        RaySceneStats ray_stats;
        rays = std::make_unique<RayScene>(scene, ray_stats);
        stats.add("bvh_triangles", ray_stats.triangles);
        stats.add("bvh_shared_vertex_buffers", ray_stats.shared_vertex_buffers);
        stats.add("bvh_copied_vertex_buffers", ray_stats.copied_vertex_buffers);
      }
    }
    const RayScene *shadows = settings.lighting.shadows ? rays.get() : nullptr;
    {
      StageTimer timer(stats, "shading");
      LightingCounters lighting;
      shade(scene, out.gbuffer, out.camera, out.lights.lights, grid, shadows, settings.lighting, out.beauty, lighting);
      add_lighting_counters(stats, lighting);
    }
    add_geometry_counters(stats, counters);
    stats.measures["geometry_setup_ms"] = double(counters.setup_ns) * 1e-6;
    stats.measures["geometry_raster_thread_ms"] = double(counters.raster_ns) * 1e-6;
    stats.measures["geometry_resolve_thread_ms"] = double(counters.resolve_ns) * 1e-6;
  });
  add_load_counters(stats, scene.counters);
  stats.add("threads", uint64_t(threads));
  return out;
}

} // namespace dsr
