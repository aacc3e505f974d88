// Geometry pass benchmark: loaded scene -> filled G-buffer at 1920x1080, no file I/O, with 1 and
// 2 threads, on Igea, MetalRoughSpheresNoTextures, DamagedHelmet (five textures, normal-mapped) and
// the generated atrium.
//
//   build/bench/geometry_pass_bench [--benchmark_filter=Igea] [--benchmark_repetitions=5]
//
// Reported per frame: wall time (real_time), process CPU time summed over threads (cpu_ms, which
// includes TBB workers spinning while they wait for work), its split into setup (transform, clip,
// snap, bin: wall), raster and resolve (summed over tiles), triangles and covered pixels per second.
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>

#include <benchmark/benchmark.h>
#include <tbb/task_arena.h>

#include "bench_scenes.hpp"
#include "dsr/geometry_pass.hpp"
#include "dsr/load_gltf.hpp"
#include "dsr/scene_info.hpp"
#include "dsr/stats.hpp"
#include "util/clock.hpp"

namespace {

const dsr::Scene *scene(const std::string &name) {
  static std::map<std::string, std::unique_ptr<dsr::Scene>> cache;
  auto &slot = cache[name];
  if (!slot) {
    const auto file = dsr::bench::scene_file(name);
    if (!file) return nullptr;
    slot = std::make_unique<dsr::Scene>(dsr::load_gltf(*file));
  }
  return slot.get();
}

// What the lighting stage reads: depth, normal, material values and ids (56 bytes per pixel).
const dsr::LayerSet kDeferredLayers{dsr::Layer::Z,         dsr::Layer::N,        dsr::Layer::Albedo,
                                    dsr::Layer::Roughness, dsr::Layer::Metallic, dsr::Layer::Occlusion,
                                    dsr::Layer::Emission,  dsr::Layer::Id};

void BM_GeometryPass(benchmark::State &state, const std::string &name) {
  const dsr::Scene *s = scene(name);
  if (!s) {
    state.SkipWithError(("scene " + name + " not found under scenes/ or $DSR_SCENES").c_str());
    return;
  }
  const int threads = int(state.range(0));
  dsr::RenderSettings settings;
  settings.width = 1920;
  settings.height = 1080;
  if (name == "atrium") settings.camera.gltf_camera = "0";
  const dsr::Camera camera = dsr::make_camera(*s, settings.camera, settings.width, settings.height);
  const dsr::LayerSet layers = dsr::gbuffer_layers_needed(*s, kDeferredLayers);
  tbb::task_arena arena(threads);
  dsr::GBuffer gbuffer; // reused across frames, as a renderer keeps its render targets
  dsr::GeometryWorkspace workspace;
  dsr::GeometryCounters counters;
  arena.execute(
      [&] { dsr::render_gbuffer(*s, camera, dsr::raster_params(settings), layers, gbuffer, counters, &workspace); });
  double cpu_ms = 0.0, setup_ms = 0.0, raster_ms = 0.0, resolve_ms = 0.0;
  for (auto _ : state) {
    const double cpu0 = dsr::process_cpu_ms();
    arena.execute(
        [&] { dsr::render_gbuffer(*s, camera, dsr::raster_params(settings), layers, gbuffer, counters, &workspace); });
    cpu_ms += dsr::process_cpu_ms() - cpu0;
    setup_ms += double(counters.setup_ns) * 1e-6;
    raster_ms += double(counters.raster_ns) * 1e-6;
    resolve_ms += double(counters.resolve_ns) * 1e-6;
    benchmark::DoNotOptimize(gbuffer.depth.data());
  }
  const double frames = double(state.iterations());
  state.counters["cpu_ms"] = cpu_ms / frames;
  state.counters["setup_ms"] = setup_ms / frames;     // wall, all threads
  state.counters["raster_ms"] = raster_ms / frames;   // summed over tiles (thread time)
  state.counters["resolve_ms"] = resolve_ms / frames; // summed over tiles (thread time)
  state.counters["triangles"] = double(counters.triangles_submitted);
  state.counters["binned"] = double(counters.triangles_binned);
  state.counters["pixels"] = double(counters.pixels_covered);
  state.counters["tri_per_s"] =
      benchmark::Counter(double(counters.triangles_submitted) * frames, benchmark::Counter::kIsRate);
  state.counters["px_per_s"] =
      benchmark::Counter(double(counters.pixels_covered) * frames, benchmark::Counter::kIsRate);
}

} // namespace

BENCHMARK_CAPTURE(BM_GeometryPass, Igea, std::string("Igea"))
    ->Arg(1)
    ->Arg(2)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_GeometryPass, MetalRoughSpheresNoTextures, std::string("MetalRoughSpheresNoTextures"))
    ->Arg(1)
    ->Arg(2)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_GeometryPass, DamagedHelmet, std::string("DamagedHelmet"))
    ->Arg(1)
    ->Arg(2)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_GeometryPass, Atrium, std::string("atrium"))
    ->Arg(1)
    ->Arg(2)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
