// Post-processing benchmark: each stage of a post chain on the 1920x1080 beauty of DamagedHelmet
// (rendered once, default light, spp 1), one thread.
//
//   build/bench/post_bench [--benchmark_filter=Fxaa] [--benchmark_repetitions=3]
//
// Counters: cpu_ms (the chain, CPU per frame), ns_per_pixel. Every chain ends with the 8-bit display
// encoding and a copy of its output: ManualExposure (a multiply) is that baseline, to subtract.
#include <memory>

#include <benchmark/benchmark.h>
#include <tbb/task_arena.h>

#include "bench_scenes.hpp"
#include "dsr/post.hpp"
#include "dsr/render.hpp"
#include "util/clock.hpp"

namespace {

// The beauty's RGB, exposed and tone-mapped (FXAA's input) once.
struct PostFrame {
  dsr::RgbImage hdr, ldr;
};

const PostFrame *post_frame() {
  static std::unique_ptr<PostFrame> frame;
  if (frame) return frame.get();
  const auto file = dsr::bench::scene_file("DamagedHelmet");
  if (!file) return nullptr;
  const dsr::Scene scene = dsr::load_gltf(*file);
  dsr::RenderSettings s;
  s.width = 1920;
  s.height = 1080;
  dsr::RenderStats stats;
  dsr::RenderOutput out = dsr::render(scene, s, stats);
  frame = std::make_unique<PostFrame>();
  frame->hdr.width = s.width;
  frame->hdr.height = s.height;
  for (size_t c = 0; c < 3; ++c)
    frame->hdr.rgb[c] = out.beauty.rgba[c];
  const dsr::PostChain ldr = dsr::parse_post_chain("exposure:auto;tonemap:pbr-neutral", "bench");
  frame->ldr = dsr::apply_post_chain(ldr, frame->hdr).stages.back().second;
  return frame.get();
}

void run_chain(benchmark::State &state, const char *chain_text, bool ldr_input) {
  const PostFrame *f = post_frame();
  if (!f) {
    state.SkipWithError("DamagedHelmet not found");
    return;
  }
  const dsr::PostChain chain = dsr::parse_post_chain(chain_text, "bench");
  const dsr::RgbImage &input = ldr_input ? f->ldr : f->hdr;
  tbb::task_arena one(1);
  double cpu_ms = 0.0;
  for (auto _ : state) {
    const double start = dsr::process_cpu_ms();
    one.execute([&] { benchmark::DoNotOptimize(dsr::apply_post_chain(chain, input)); });
    cpu_ms += dsr::process_cpu_ms() - start;
  }
  const double per_frame = cpu_ms / double(state.iterations());
  state.counters["cpu_ms"] = per_frame;
  state.counters["ns_per_pixel"] = per_frame * 1e6 / (double(input.width) * double(input.height));
}

} // namespace

BENCHMARK_CAPTURE(run_chain, ManualExposure, "exposure:manual", false)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(run_chain, ExposureAuto, "exposure:auto", false)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(run_chain, ExposureAutoPercentiles, "exposure:auto,low_percentile=1,high_percentile=99", false)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(run_chain, BloomGaussian8, "bloom:gaussian,sigma=8", false)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(run_chain, BloomPyramid6, "bloom:pyramid,levels=6", false)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(run_chain, ReinhardExtended, "tonemap:reinhard-extended", false)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(run_chain, PbrNeutral, "tonemap:pbr-neutral", false)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(run_chain, AcesHill, "tonemap:aces-hill", false)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(run_chain, Fxaa12, "fxaa:preset=12", true)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(run_chain, Fxaa29, "fxaa:preset=29", true)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(run_chain, Fxaa39, "fxaa:preset=39", true)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
