// A project outside dsr that finds the installed package and renders a scene with it.
#include <cstdio>

#include <dsr/load_gltf.hpp>
#include <dsr/render.hpp>

int main(int argc, char **argv) {
  if (argc != 2) return 2;
  const dsr::Scene scene = dsr::load_gltf(argv[1]);
  dsr::RenderSettings settings;
  settings.width = 64;
  settings.height = 32;
  dsr::RenderStats stats;
  dsr::render(scene, settings, stats);
  std::printf("pixels_covered %llu\n", static_cast<unsigned long long>(stats.counters["pixels_covered"]));
  return stats.counters["pixels_covered"] > 0 ? 0 : 1;
}
