// Shadow benchmark: culling + shading with ray-traced shadows of a fixed 1920x1080 G-buffer (the
// generated atrium with its camera; Igea auto-framed) with 1, 8 and 64 point lights without range
// (culled at the default threshold, which is beyond both scenes: every light reaches every
// pixel it faces), placed at random in the scene's bounds, one thread. In the same run it measures the
// unshadowed stage, so that the shadow part of the stage can be set against the time spent inside
// Embree's rtcOccluded16 for the rays it casts.
//
//   build/bench/shadow_bench [--benchmark_filter=Igea] [--benchmark_repetitions=3]
//
// Counters: cpu_ms (shadowed stage, CPU per frame), unshadowed_cpu_ms, trace_ms (inside Embree),
// overhead (shadow part of the stage / trace_ms: 1.0 means nothing but Embree), rays,
// mrays_per_s (per core, inside Embree), skipped_unreached and skipped_culled (shares of the lit
// pixels' pixel-light pairs for which no ray was cast, by reason), bvh_ms (BVH build CPU).
//
// BM_ShadowMaps: the same frames shadowed by 512^2 shadow maps (six per point light) with each
// filter: maps_cpu_ms (rendering the maps, moment maps' build included), cpu_ms (culling and
// shading with the lookups), ns_per_lookup (the shadowed stage less the unshadowed one, per
// pixel-light lookup), mtriangles_per_s and mtexels_per_s (the depth-only passes: triangles binned
// and texels per second of maps_cpu_ms), frame_cpu_ms (maps + stage: against BM_Shadows' cpu_ms
// plus bvh_ms, the ray-traced frame).
#include <map>
#include <memory>

#include <benchmark/benchmark.h>
#include <tbb/task_arena.h>

#include "bench_scenes.hpp"
#include "dsr/geometry_pass.hpp"
#include "dsr/lighting_pass.hpp"
#include "dsr/load_gltf.hpp"
#include "dsr/ray_scene.hpp"
#include "dsr/shadow_maps.hpp"
#include "dsr/stats.hpp"
#include "util/clock.hpp"

namespace {

// The benchmark frame with its BVH, built once with one thread.
struct ShadowFrame {
  const dsr::bench::Frame *frame;
  std::unique_ptr<dsr::RayScene> rays;
  dsr::RaySceneStats ray_stats;
};

const ShadowFrame *shadow_frame(const std::string &name) {
  static std::map<std::string, std::unique_ptr<ShadowFrame>> cache;
  auto &slot = cache[name];
  if (!slot) {
    const dsr::bench::Frame *f = dsr::bench::frame(name);
    if (!f) return nullptr;
    slot = std::make_unique<ShadowFrame>();
    slot->frame = f;
    tbb::task_arena one(1);
    one.execute([&] { slot->rays = std::make_unique<dsr::RayScene>(f->scene, slot->ray_stats); });
  }
  return slot.get();
}

// The benchmark's frame and its state.range(0) point lights; nullptr, the benchmark skipped, when
// the scene is not found.
const ShadowFrame *frame_with_lights(benchmark::State &state, const std::string &name,
                                     std::vector<dsr::Light> &lights) {
  const ShadowFrame *sf = shadow_frame(name);
  if (!sf) {
    state.SkipWithError("scene not found");
    return nullptr;
  }
  lights = dsr::bench::point_lights(sf->frame->scene, int(state.range(0)), true);
  return sf;
}

// One frame's culling and shading in `arena`, occluded by `occluders`: its process CPU ms.
double shade_stage(tbb::task_arena &arena, const dsr::bench::Frame &f, const std::vector<dsr::Light> &lights,
                   dsr::Occluders occluders, const dsr::LightingSettings &settings, dsr::ShadedImage &image,
                   dsr::LightingCounters &counters) {
  double cpu = 0.0;
  arena.execute([&] {
    counters = {};
    const double cpu0 = dsr::process_cpu_ms();
    const dsr::LightGrid grid = dsr::cull_lights(f.gbuffer, f.camera, lights, settings);
    dsr::shade(f.scene, f.gbuffer, f.camera, lights, grid, occluders, settings, image, counters);
    benchmark::DoNotOptimize(image.rgba[0].data());
    cpu = dsr::process_cpu_ms() - cpu0;
  });
  return cpu;
}

void BM_Shadows(benchmark::State &state, const std::string &name) {
  std::vector<dsr::Light> lights;
  const ShadowFrame *sf = frame_with_lights(state, name, lights);
  if (!sf) return;
  const dsr::bench::Frame *f = sf->frame;
  dsr::LightingSettings settings;
  settings.shadow_packets = state.range(1) != 0;
  tbb::task_arena arena(1);
  dsr::ShadedImage image;
  dsr::LightingCounters counters;
  const auto stage = [&](const dsr::RayScene *rays) {
    return shade_stage(arena, *f, lights, rays, settings, image, counters);
  };
  stage(nullptr); // first touch of the image's memory
  double unshadowed = 0.0;
  for (int k = 0; k < 3; ++k)
    unshadowed += stage(nullptr) / 3.0;
  double cpu_ms = 0.0, trace_ms = 0.0;
  for (auto _ : state) {
    cpu_ms += stage(sf->rays.get());
    trace_ms += double(counters.shadow_trace_ns) * 1e-6;
  }
  const double frames = double(state.iterations());
  cpu_ms /= frames;
  trace_ms /= frames;
  const double pairs = double(counters.pixel_light_evaluations + counters.shadow_rays_skipped_culled);
  state.counters["cpu_ms"] = cpu_ms;
  state.counters["unshadowed_cpu_ms"] = unshadowed;
  state.counters["trace_ms"] = trace_ms;
  state.counters["overhead"] = trace_ms > 0.0 ? (cpu_ms - unshadowed) / trace_ms : 0.0;
  state.counters["rays"] = double(counters.shadow_rays_cast);
  state.counters["mrays_per_s"] = trace_ms > 0.0 ? double(counters.shadow_rays_cast) / trace_ms * 1e-3 : 0.0;
  state.counters["skipped_unreached"] = pairs > 0.0 ? double(counters.shadow_rays_skipped_unreached) / pairs : 0.0;
  state.counters["skipped_culled"] = pairs > 0.0 ? double(counters.shadow_rays_skipped_culled) / pairs : 0.0;
  state.counters["bvh_ms"] = sf->ray_stats.build_cpu_ms;
}

void BM_ShadowMaps(benchmark::State &state, const std::string &name) {
  std::vector<dsr::Light> lights;
  const ShadowFrame *sf = frame_with_lights(state, name, lights);
  if (!sf) return;
  const dsr::bench::Frame *f = sf->frame;
  constexpr dsr::ShadowFilter kFilters[] = {
      dsr::ShadowFilter::Hard,    dsr::ShadowFilter::Bilinear, dsr::ShadowFilter::Pcf,   dsr::ShadowFilter::Optimized,
      dsr::ShadowFilter::Poisson, dsr::ShadowFilter::Vsm,      dsr::ShadowFilter::Evsm4, dsr::ShadowFilter::Msm};
  dsr::LightingSettings settings;
  settings.shadows = dsr::ShadowMethod::ShadowMap;
  settings.shadow_map.size = 512;
  settings.shadow_map.filter = kFilters[state.range(1)];
  settings.shadow_map.pcf_size = 5;
  tbb::task_arena arena(1);
  dsr::ShadedImage image;
  dsr::LightingCounters counters;
  dsr::ShadowMapCounters map_counters;
  const auto stage = [&](const dsr::ShadowMaps *maps) {
    return shade_stage(arena, *f, lights, maps ? dsr::Occluders::shadow_maps(*maps) : dsr::Occluders(), settings, image,
                       counters);
  };
  stage(nullptr); // first touch of the image's memory
  const double unshadowed = stage(nullptr);
  double maps_ms = 0.0, cpu_ms = 0.0;
  for (auto _ : state) {
    dsr::ShadowMaps maps;
    arena.execute([&] {
      map_counters = {};
      const double cpu0 = dsr::process_cpu_ms();
      maps = dsr::render_shadow_maps(f->scene, f->camera, lights, settings.shadow_map, map_counters);
      maps_ms += dsr::process_cpu_ms() - cpu0;
    });
    cpu_ms += stage(&maps);
  }
  const double frames = double(state.iterations());
  maps_ms /= frames;
  cpu_ms /= frames;
  const double texels = double(map_counters.maps_rendered) * 512.0 * 512.0;
  state.counters["maps_cpu_ms"] = maps_ms;
  state.counters["cpu_ms"] = cpu_ms;
  state.counters["frame_cpu_ms"] = maps_ms + cpu_ms;
  state.counters["lookups"] = double(counters.shadow_map_lookups);
  state.counters["ns_per_lookup"] =
      counters.shadow_map_lookups ? (cpu_ms - unshadowed) * 1e6 / double(counters.shadow_map_lookups) : 0.0;
  state.counters["mtriangles_per_s"] = maps_ms > 0.0 ? double(map_counters.triangles_binned) / maps_ms * 1e-3 : 0.0;
  state.counters["mtexels_per_s"] = maps_ms > 0.0 ? texels / maps_ms * 1e-3 : 0.0;
}

} // namespace

// Second argument: 1 = rtcOccluded16 packets, 0 = rtcOccluded1 per ray.
BENCHMARK_CAPTURE(BM_Shadows, Igea, std::string("Igea"))
    ->ArgsProduct({{1, 8, 64}, {1, 0}})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Shadows, Atrium, std::string("atrium"))
    ->ArgsProduct({{1, 8, 64}, {1, 0}})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

// Second argument: the filter, hard, bilinear, pcf5, optimized5, poisson16, vsm, evsm4, msm.
BENCHMARK_CAPTURE(BM_ShadowMaps, Igea, std::string("Igea"))
    ->ArgsProduct({{1, 8, 64}, {0, 1, 2, 3, 4, 5, 6, 7}})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_ShadowMaps, Atrium, std::string("atrium"))
    ->ArgsProduct({{1, 8, 64}, {0, 1, 2, 3, 4, 5, 6, 7}})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
