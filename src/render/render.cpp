#include "dsr/render.hpp"

#include <thread>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "dsr/geometry_pass.hpp"

namespace dsr {

Image compose_unlit_beauty(const GBuffer &gb) {
  Image img;
  img.width = gb.width;
  img.height = gb.height;
  const size_t n = gb.pixel_count();
  for (auto &plane : img.rgba)
    plane.resize(n);
  const bool emits = gb.layers.contains(Layer::Emission);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 16384), [&](const tbb::blocked_range<size_t> &r) {
    for (size_t i = r.begin(); i != r.end(); ++i) {
      const bool hit = gb.covered(i);
      for (int c = 0; c < 3; ++c)
        img.rgba[size_t(c)][i] =
            hit ? gb.plane(Layer::Albedo, c)[i] + (emits ? gb.plane(Layer::Emission, c)[i] : 0.0f) : 0.0f;
      img.rgba[3][i] = hit ? 1.0f : 0.0f;
    }
  });
  return img;
}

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
}

} // namespace

RenderOutput render(const Scene &scene, const RenderSettings &settings, RenderStats &stats) {
  const int threads = settings.threads > 0 ? settings.threads : int(std::thread::hardware_concurrency());
  tbb::task_arena arena(std::max(threads, 1));
  RenderOutput out;
  arena.execute([&] {
    out.camera = make_camera(scene, settings.camera, settings.width, settings.height);
    GeometryCounters counters;
    {
      StageTimer timer(stats, "geometry");
      render_gbuffer(scene, out.camera, settings, gbuffer_layers_needed(scene, settings.aovs), out.gbuffer, counters);
    }
    {
      StageTimer timer(stats, "shading");
      out.beauty = compose_unlit_beauty(out.gbuffer);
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
