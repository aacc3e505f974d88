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
#include <map>
#include <memory>

#include <benchmark/benchmark.h>
#include <tbb/task_arena.h>

#include "bench_scenes.hpp"
#include "dsr/geometry_pass.hpp"
#include "dsr/lighting_pass.hpp"
#include "dsr/load_gltf.hpp"
#include "dsr/ray_scene.hpp"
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

void BM_Shadows(benchmark::State &state, const std::string &name) {
  const ShadowFrame *sf = shadow_frame(name);
  if (!sf) {
    state.SkipWithError("scene not found");
    return;
  }
  const dsr::bench::Frame *f = sf->frame;
  const std::vector<dsr::Light> lights = dsr::bench::point_lights(f->scene, int(state.range(0)), true);
  dsr::LightingSettings settings;
  settings.shadow_packets = state.range(1) != 0;
  tbb::task_arena arena(1);
  dsr::ShadedImage image;
  dsr::LightingCounters counters;
  auto stage = [&](const dsr::RayScene *rays) {
    double cpu = 0.0;
    arena.execute([&] {
      counters = {};
      const double cpu0 = dsr::process_cpu_ms();
      const dsr::LightGrid grid = dsr::cull_lights(f->gbuffer, f->camera, lights, settings);
      dsr::shade(f->scene, f->gbuffer, f->camera, lights, grid, rays, settings, image, counters);
      benchmark::DoNotOptimize(image.rgba[0].data());
      cpu = dsr::process_cpu_ms() - cpu0;
    });
    return cpu;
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

BENCHMARK_MAIN();
