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

namespace {

struct Frame {
  dsr::Scene scene;
  dsr::Camera camera;
  dsr::GBuffer gbuffer;
  std::unique_ptr<dsr::RayScene> rays;
  dsr::RaySceneStats ray_stats;
};

const Frame *frame(const std::string &name) {
  static std::map<std::string, std::unique_ptr<Frame>> cache;
  auto &slot = cache[name];
  if (!slot) {
    const auto file = dsr::bench::scene_file(name);
    if (!file) return nullptr;
    slot = std::make_unique<Frame>();
    slot->scene = dsr::load_gltf(*file);
    dsr::RenderSettings s;
    s.width = 1920;
    s.height = 1080;
    if (name == "atrium") s.camera.gltf_camera = "0";
    slot->camera = dsr::make_camera(slot->scene, s.camera, s.width, s.height);
    dsr::GeometryCounters gc;
    dsr::render_gbuffer(slot->scene, slot->camera, s, dsr::gbuffer_layers_needed(slot->scene, dsr::lighting_inputs({})),
                        slot->gbuffer, gc);
    tbb::task_arena one(1);
    one.execute([&] { slot->rays = std::make_unique<dsr::RayScene>(slot->scene, slot->ray_stats); });
  }
  return slot.get();
}

std::vector<dsr::Light> point_lights(const dsr::Scene &scene, int count) {
  std::vector<dsr::Light> out;
  const glm::vec3 lo = scene.bounds.min, hi = scene.bounds.max;
  uint32_t state = 5;
  auto rnd = [&] {
    state = state * 1664525u + 1013904223u;
    return float(state >> 8) / float(1 << 24);
  };
  for (int i = 0; i < count; ++i) {
    dsr::Light l;
    l.position = lo + glm::vec3(rnd(), rnd(), rnd()) * (hi - lo);
    l.intensity = 1.0f;
    out.push_back(l);
  }
  return out;
}

void BM_Shadows(benchmark::State &state, const std::string &name) {
  const Frame *f = frame(name);
  if (!f) {
    state.SkipWithError("scene not found");
    return;
  }
  const std::vector<dsr::Light> lights = point_lights(f->scene, int(state.range(0)));
  const dsr::LightingSettings settings;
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
    cpu_ms += stage(f->rays.get());
    trace_ms += double(counters.shadow_trace_ns) * 1e-6;
  }
  const double frames = double(state.iterations());
  cpu_ms /= frames;
  trace_ms /= frames;
  const double pairs = double(counters.pixel_light_evaluations + counters.shadow_pairs_culled);
  state.counters["cpu_ms"] = cpu_ms;
  state.counters["unshadowed_cpu_ms"] = unshadowed;
  state.counters["trace_ms"] = trace_ms;
  state.counters["overhead"] = trace_ms > 0.0 ? (cpu_ms - unshadowed) / trace_ms : 0.0;
  state.counters["rays"] = double(counters.shadow_rays);
  state.counters["mrays_per_s"] = trace_ms > 0.0 ? double(counters.shadow_rays) / trace_ms * 1e-3 : 0.0;
  state.counters["skipped_unreached"] = pairs > 0.0 ? double(counters.shadow_pairs_unreached) / pairs : 0.0;
  state.counters["skipped_culled"] = pairs > 0.0 ? double(counters.shadow_pairs_culled) / pairs : 0.0;
  state.counters["bvh_ms"] = f->ray_stats.build_cpu_ms;
}

} // namespace

BENCHMARK_CAPTURE(BM_Shadows, Igea, std::string("Igea"))
    ->Arg(1)
    ->Arg(8)
    ->Arg(64)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Shadows, Atrium, std::string("atrium"))
    ->Arg(1)
    ->Arg(8)
    ->Arg(64)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
