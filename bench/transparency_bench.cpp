// The forward pass and multi-sample rendering, through the whole pipeline (render()) at 1920x1080:
//   BM_ForwardPass/Q/T: an opaque floor under Q overlapping alpha-BLEND quads (each about a
//     quarter of the screen), T threads; the transparency stage's CPU time per fragment.
//   BM_Spp/N/T: Igea with 64 point lights, unshadowed, N samples per pixel; compare the cpu_ms of
//     N = 4 and 16 with N = 1 in the same run.
#include <map>
#include <string>

#include <benchmark/benchmark.h>

#include "bench_scenes.hpp"
#include "dsr/render.hpp"
#include "dsr/stats.hpp"
#include "scene_gen/lcg.hpp"
#include "util/clock.hpp"

namespace {

dsr::Scene overlapping_quads(int quads) {
  dsr::Scene s;
  auto add = [&](std::vector<glm::vec3> positions, dsr::Material m) {
    dsr::Primitive p;
    p.positions = std::move(positions);
    p.indices = {0, 1, 2, 0, 2, 3};
    p.normals.assign(4, glm::vec3(0, 0, 1));
    p.material = int(s.materials.size());
    for (const auto &v : p.positions)
      p.bounds.extend(v);
    s.materials.push_back(m);
    s.primitives.push_back(std::move(p));
    s.instances.push_back(
        dsr::make_instance(glm::mat4(1.0f), int(s.primitives.size()) - 1, -1, s.primitives.back().bounds));
    s.bounds.extend(s.instances.back().world_bounds);
  };
  add({{-20, -12, -10}, {20, -12, -10}, {20, 12, -10}, {-20, 12, -10}}, dsr::Material{});
  dsr::gen::Lcg lcg{7};
  auto rnd = [&] { return lcg.uniform(); };
  for (int q = 0; q < quads; ++q) {
    dsr::Material m;
    m.alpha_mode = dsr::AlphaMode::Blend;
    m.base_color_factor = glm::vec4(rnd(), rnd(), rnd(), 0.3f + 0.5f * rnd());
    m.roughness_factor = 0.5f;
    m.metallic_factor = 0.0f;
    const float x = -8.0f + 8.0f * rnd(), y = -4.5f + 4.5f * rnd(), z = -9.0f + 8.0f * rnd();
    // At depth z, a quarter of the view's width and height at the floor scaled to depth.
    const float hw = 0.25f * 16.0f * (10.0f + z) / 20.0f + 2.0f, hh = hw * 9.0f / 16.0f;
    add({{x - hw, y - hh, z}, {x + hw, y - hh, z}, {x + hw, y + hh, z}, {x - hw, y + hh, z}}, m);
  }
  return s;
}

dsr::RenderSettings settings_1080p(int threads) {
  dsr::RenderSettings s;
  s.width = 1920;
  s.height = 1080;
  s.threads = threads;
  s.lighting.shadows = dsr::ShadowMethod::None;
  return s;
}

void BM_ForwardPass(benchmark::State &state) {
  const dsr::Scene scene = overlapping_quads(int(state.range(0)));
  dsr::RenderSettings s = settings_1080p(int(state.range(1)));
  s.camera.eye = glm::vec3(0.0f, 0.0f, 10.0f);
  s.camera.target = glm::vec3(0.0f);
  s.camera.yfov_degrees = 60.0f;
  dsr::Light sun;
  sun.type = dsr::LightType::Directional;
  sun.direction = glm::normalize(glm::vec3(0.3f, -0.4f, -1.0f));
  sun.intensity = 3.0f;
  const std::vector<dsr::Light> lights{sun};
  s.lights_mode = dsr::LightsMode::Replace;
  double cpu_ms = 0.0, fragments = 0.0, layers = 0.0;
  for (auto _ : state) {
    dsr::RenderStats stats;
    benchmark::DoNotOptimize(dsr::render(scene, s, stats, {&lights}).beauty.rgba[0].data());
    cpu_ms += stats.stages["transparency"].cpu_ms;
    fragments = double(stats.counters["transparent_fragments"]);
    layers = double(stats.counters["transparent_layers_max"]);
  }
  const double n = double(state.iterations());
  state.counters["transparency_cpu_ms"] = cpu_ms / n;
  state.counters["fragments"] = fragments;
  state.counters["layers_max"] = layers;
  state.counters["cpu_ns_per_fragment"] = fragments > 0 ? cpu_ms / n * 1e6 / fragments : 0.0;
}

void BM_Spp(benchmark::State &state) {
  const dsr::bench::Frame *f = dsr::bench::frame("Igea");
  if (!f) {
    state.SkipWithError("scene not found");
    return;
  }
  dsr::RenderSettings s = settings_1080p(int(state.range(1)));
  s.spp = int(state.range(0));
  const std::vector<dsr::Light> lights = dsr::bench::point_lights(f->scene, 64);
  s.lights_mode = dsr::LightsMode::Replace;
  double cpu_ms = 0.0;
  std::map<std::string, double> stages;
  for (auto _ : state) {
    dsr::RenderStats stats;
    const double cpu0 = dsr::process_cpu_ms();
    benchmark::DoNotOptimize(dsr::render(f->scene, s, stats, {&lights}).beauty.rgba[0].data());
    cpu_ms += dsr::process_cpu_ms() - cpu0;
    for (const auto &[name, time] : stats.stages)
      stages[name] += time.cpu_ms;
  }
  const double n = double(state.iterations());
  state.counters["cpu_ms"] = cpu_ms / n;
  for (const auto &[name, ms] : stages)
    state.counters[name + "_cpu_ms"] = ms / n;
}

} // namespace

BENCHMARK(BM_ForwardPass)->ArgsProduct({{1, 4, 16, 64}, {2}})->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Spp)->ArgsProduct({{1, 4, 16}, {2}})->UseRealTime()->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
