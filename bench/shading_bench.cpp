// Lighting stage benchmark: light culling + shading of a 1920x1080 G-buffer of the generated
// atrium and of Igea, with 1, 16, 64, 256 and 4096 point lights (range = scene diagonal / 20), tiled
// culling versus none, 1 and 2 threads. For scale, BM_BareKernel runs a branch-free Cook-Torrance
// loop over structure-of-arrays inputs (what the compiler auto-vectorizes) in the same run.
// BM_Frame is the whole unshadowed 1080p Igea frame; BM_WriteExr its EXR write.
//
//   build/bench/shading_bench [--benchmark_filter=Igea] [--benchmark_repetitions=3]
//
// Counters: cpu_ms (process CPU time per frame), ns_per_eval (CPU ns per pixel-light evaluation),
// evaluations (pixel-light pairs per frame), lights_per_tile_avg.
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>

#include <benchmark/benchmark.h>
#include <tbb/task_arena.h>

#include "bench_scenes.hpp"
#include "dsr/geometry_pass.hpp"
#include "dsr/lighting_pass.hpp"
#include "dsr/load_gltf.hpp"
#include "dsr/output.hpp"
#include "dsr/render.hpp"
#include "dsr/scene_info.hpp"
#include "dsr/stats.hpp"
#include "util/clock.hpp"

namespace {

using dsr::bench::frame;
using dsr::bench::Frame;
using dsr::bench::point_lights;

void BM_Shading(benchmark::State &state, const std::string &name, bool unbounded) {
  const Frame *f = frame(name);
  if (!f) {
    state.SkipWithError("scene not found");
    return;
  }
  const int lights_count = int(state.range(0));
  const bool tiled = state.range(1) != 0;
  const int threads = int(state.range(2));
  const std::vector<dsr::Light> lights = point_lights(f->scene, lights_count, unbounded);
  dsr::LightingSettings settings;
  settings.tiled_culling = tiled;
  tbb::task_arena arena(threads);
  dsr::LightingCounters counters;
  dsr::ShadedImage image; // reused across frames, as a renderer keeps its render targets
  double cpu_ms = 0.0, cull_cpu_ms = 0.0;
  auto frame_once = [&] {
    arena.execute([&] {
      counters = {};
      const double cpu0 = dsr::process_cpu_ms();
      const dsr::LightGrid grid = dsr::cull_lights(f->gbuffer, f->camera, lights, settings);
      const double cpu1 = dsr::process_cpu_ms();
      dsr::shade(f->scene, f->gbuffer, f->camera, lights, grid, nullptr, settings, image, counters);
      benchmark::DoNotOptimize(image.rgba[0].data());
      cull_cpu_ms += cpu1 - cpu0;
      cpu_ms += dsr::process_cpu_ms() - cpu0;
    });
  };
  frame_once(); // first touch of the image's memory is not part of a frame
  cpu_ms = cull_cpu_ms = 0.0;
  for (auto _ : state)
    frame_once();
  const double frames = double(state.iterations());
  state.counters["cpu_ms"] = cpu_ms / frames;
  state.counters["cull_share"] = cpu_ms > 0.0 ? cull_cpu_ms / cpu_ms : 0.0;
  state.counters["evaluations"] = double(counters.pixel_light_evaluations);
  state.counters["ns_per_eval"] =
      counters.pixel_light_evaluations ? cpu_ms / frames * 1e6 / double(counters.pixel_light_evaluations) : 0.0;
  state.counters["lights_per_tile_avg"] = counters.lights_per_tile_avg;
}

struct SoaSamples {
  std::vector<float> px, py, pz, nx, ny, nz, base, rough, metal, out;
};

// A branch-free Cook-Torrance (specification mix, one color channel) over SoA inputs: no light
// lists, no G-buffer indirection, one light at a time for every pixel. always_inline so that each
// caller below compiles it for its own vector width.
[[gnu::always_inline]] inline void bare_kernel(SoaSamples &s, const std::vector<dsr::Light> &lights,
                                               const glm::vec3 eye) {
  const size_t n = s.px.size();
  for (const dsr::Light &l : lights) {
    const float inv_range2 = 1.0f / (*l.range * *l.range), intensity = l.intensity;
    const glm::vec3 lp = l.position;
    float *__restrict o = s.out.data();
    const float *__restrict ppx = s.px.data(), *__restrict ppy = s.py.data(), *__restrict ppz = s.pz.data();
    const float *__restrict nx = s.nx.data(), *__restrict ny = s.ny.data(), *__restrict nz = s.nz.data();
    const float *__restrict base = s.base.data(), *__restrict rough = s.rough.data(),
                            *__restrict metal = s.metal.data();
    for (size_t i = 0; i < n; ++i) {
      const float lx = lp.x - ppx[i], ly = lp.y - ppy[i], lz = lp.z - ppz[i];
      const float d2 = std::max(lx * lx + ly * ly + lz * lz, 1e-8f), inv_d = 1.0f / std::sqrt(d2);
      const float Lx = lx * inv_d, Ly = ly * inv_d, Lz = lz * inv_d;
      float vx = eye.x - ppx[i], vy = eye.y - ppy[i], vz = eye.z - ppz[i];
      const float inv_v = 1.0f / std::sqrt(vx * vx + vy * vy + vz * vz);
      vx *= inv_v, vy *= inv_v, vz *= inv_v;
      float hx = Lx + vx, hy = Ly + vy, hz = Lz + vz;
      const float inv_h = 1.0f / std::sqrt(std::max(hx * hx + hy * hy + hz * hz, 1e-20f));
      hx *= inv_h, hy *= inv_h, hz *= inv_h;
      const float NoL = std::max(nx[i] * Lx + ny[i] * Ly + nz[i] * Lz, 0.0f);
      const float NoV = std::max(nx[i] * vx + ny[i] * vy + nz[i] * vz, 1e-4f);
      const float NoH = nx[i] * hx + ny[i] * hy + nz[i] * hz,
                  VoH = std::min(std::max(vx * hx + vy * hy + vz * hz, 0.0f), 1.0f);
      const float r = std::max(rough[i], 0.045f), a = r * r, a2 = a * a;
      const float t = NoH * NoH * (a2 - 1.0f) + 1.0f, D = a2 / (dsr::kPi<float> * t * t);
      const float vis =
          0.5f / (NoL * std::sqrt(NoV * NoV * (1 - a2) + a2) + NoV * std::sqrt(NoL * NoL * (1 - a2) + a2) + 1e-20f);
      const float x = 1.0f - VoH, x5 = x * x * x * x * x;
      const float fd = 0.04f + 0.96f * x5, fm = base[i] + (1.0f - base[i]) * x5, m = metal[i];
      const float f = (1 - m) * ((1 - fd) * base[i] * 0.318309886f + fd * D * vis) + m * fm * D * vis;
      const float q = d2 * inv_range2, w = std::min(std::max(1.0f - q * q, 0.0f), 1.0f);
      o[i] += f * NoL * intensity * w / d2;
    }
  }
}

void bare_kernel_avx2(SoaSamples &s, const std::vector<dsr::Light> &lights, glm::vec3 eye) {
  bare_kernel(s, lights, eye);
}

[[gnu::target("avx512f,avx512vl,avx512bw,avx512dq,prefer-vector-width=512")]] void
bare_kernel_avx512(SoaSamples &s, const std::vector<dsr::Light> &lights, glm::vec3 eye) {
  bare_kernel(s, lights, eye);
}

void BM_BareKernel(benchmark::State &state, bool avx512) {
  const Frame *f = frame("Igea");
  if (!f) {
    state.SkipWithError("scene not found");
    return;
  }
  if (avx512 && !__builtin_cpu_supports("avx512f")) {
    state.SkipWithError("no AVX-512 on this CPU");
    return;
  }
  const dsr::GBuffer &gb = f->gbuffer;
  SoaSamples s;
  for (size_t i = 0; i < gb.pixel_count(); ++i) {
    if (!gb.covered(i)) continue;
    s.px.push_back(gb.plane(dsr::Layer::P, 0)[i]);
    s.py.push_back(gb.plane(dsr::Layer::P, 1)[i]);
    s.pz.push_back(gb.plane(dsr::Layer::P, 2)[i]);
    s.nx.push_back(gb.plane(dsr::Layer::N, 0)[i]);
    s.ny.push_back(gb.plane(dsr::Layer::N, 1)[i]);
    s.nz.push_back(gb.plane(dsr::Layer::N, 2)[i]);
    s.base.push_back(gb.plane(dsr::Layer::Albedo, 0)[i]);
    s.rough.push_back(gb.plane(dsr::Layer::Roughness, 0)[i]);
    s.metal.push_back(gb.plane(dsr::Layer::Metallic, 0)[i]);
  }
  s.out.assign(s.px.size(), 0.0f);
  const std::vector<dsr::Light> lights = point_lights(f->scene, 16);
  for (auto _ : state) {
    (avx512 ? bare_kernel_avx512 : bare_kernel_avx2)(s, lights, f->camera.eye());
    benchmark::DoNotOptimize(s.out.data());
  }
  state.counters["ns_per_eval"] = benchmark::Counter(double(s.px.size() * lights.size()) * double(state.iterations()),
                                                     benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

// The whole unshadowed frame as a GPU deferred renderer draws it: geometry pass (G-buffer of the
// layers lighting reads), light culling and shading, Igea at 1920x1080 with 64 point lights.
void BM_Frame(benchmark::State &state) {
  const Frame *f = frame("Igea");
  if (!f) {
    state.SkipWithError("scene not found");
    return;
  }
  const std::vector<dsr::Light> lights = point_lights(f->scene, 64);
  dsr::RenderSettings s;
  s.width = 1920;
  s.height = 1080;
  dsr::LightingSettings lighting;
  lighting.shadows = dsr::ShadowMethod::None; // the unshadowed frame: no Ng plane
  const dsr::LayerSet layers = dsr::gbuffer_layers_needed(f->scene, dsr::lighting_inputs(lighting));
  tbb::task_arena arena(int(state.range(0)));
  dsr::GBuffer gbuffer;
  dsr::GeometryWorkspace workspace;
  dsr::ShadedImage image;
  auto frame_once = [&] {
    arena.execute([&] {
      dsr::GeometryCounters gc;
      dsr::LightingCounters lc;
      dsr::render_gbuffer(f->scene, f->camera, dsr::raster_params(s), layers, gbuffer, gc, &workspace,
                          {}); // as render() without AOVs
      const dsr::LightGrid grid = dsr::cull_lights(gbuffer, f->camera, lights, lighting);
      dsr::shade(f->scene, gbuffer, f->camera, lights, grid, nullptr, lighting, image, lc);
      benchmark::DoNotOptimize(image.rgba[0].data());
    });
  };
  frame_once(); // first touch of the frame's memory
  double cpu_ms = 0.0;
  for (auto _ : state) {
    const double cpu0 = dsr::process_cpu_ms();
    frame_once();
    cpu_ms += dsr::process_cpu_ms() - cpu0;
  }
  state.counters["cpu_ms"] = cpu_ms / double(state.iterations());
}

// The EXR write of Igea's unshadowed 1080p image under bench/one_shot.py's lights (64 points and
// a directional light) in steady state: the beauty alone or every layer (--aov all), with no
// compression or zip at the default level, on 1 or 2 threads. What a batch adds to each frame;
// bench/one_shot.py times the same write in a whole process.
void BM_WriteExr(benchmark::State &state) {
  const Frame *f = frame("Igea");
  if (!f) {
    state.SkipWithError("scene not found");
    return;
  }
  std::vector<dsr::Light> lights = point_lights(f->scene, 64);
  dsr::Light sun;
  sun.type = dsr::LightType::Directional;
  sun.direction = glm::normalize(glm::vec3(-0.4f, -1.0f, -0.6f));
  sun.intensity = 3.0f;
  lights.push_back(sun);
  dsr::RenderSettings s;
  s.width = 1920;
  s.height = 1080;
  s.threads = 2;
  s.lighting.shadows = dsr::ShadowMethod::None;
  s.lights_mode = dsr::LightsMode::Replace;
  const bool all_layers = state.range(0) != 0;
  if (all_layers) {
    s.aovs = dsr::LayerSet::all();
    s.lighting.split_layers = s.lighting.lights_layer = true;
  }
  dsr::RenderStats stats;
  const dsr::RenderOutput out = dsr::render(f->scene, s, stats, {.lights = &lights});
  dsr::ExrOptions options;
  options.compression = state.range(1) != 0 ? dsr::ExrCompression::Zip : dsr::ExrCompression::None;
  options.threads = int(state.range(2));
  options.layers = out.gbuffer.layers & s.aovs;
  const std::filesystem::path file = std::filesystem::temp_directory_path() / "dsr_write_bench.exr";
  dsr::write_exr(file, out, options); // the first write's memory and page cache
  double cpu_ms = 0.0;
  for (auto _ : state) {
    const double cpu0 = dsr::process_cpu_ms();
    dsr::write_exr(file, out, options);
    cpu_ms += dsr::process_cpu_ms() - cpu0;
  }
  state.counters["cpu_ms"] = cpu_ms / double(state.iterations());
  state.counters["MB"] = double(std::filesystem::file_size(file)) / 1e6;
  std::filesystem::remove(file);
}

} // namespace

BENCHMARK_CAPTURE(BM_BareKernel, avx2, false)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_BareKernel, avx512, true)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Shading, Igea, std::string("Igea"), false)
    ->ArgsProduct({{1, 16, 64, 256, 4096}, {1, 0}, {1, 2}})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Shading, Atrium, std::string("atrium"), false)
    ->ArgsProduct({{1, 16, 64, 256, 4096}, {1, 0}, {1, 2}})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

BENCHMARK_CAPTURE(BM_Shading, IgeaUnbounded, std::string("Igea"), true)
    ->ArgsProduct({{16, 64}, {1}, {1}})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

BENCHMARK(BM_Frame)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
// layers (0 beauty, 1 all), compression (0 none, 1 zip), threads
BENCHMARK(BM_WriteExr)
    ->ArgsProduct({{0, 1}, {0, 1}, {1, 2}})
    ->ArgNames({"all", "zip", "threads"})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
