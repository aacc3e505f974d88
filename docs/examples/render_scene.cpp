// Renders a glTF scene with dsr's library and writes the EXR with three G-buffer layers:
// the core of `dsr render` in a few lines. Usage: render_scene SCENE.gltf OUT.exr
#include <cstdio>

#include <dsr/error.hpp>
#include <dsr/load_gltf.hpp>
#include <dsr/output.hpp>
#include <dsr/render.hpp>

int main(int argc, char **argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: render_scene SCENE.gltf OUT.exr\n");
    return 2;
  }
  try {
    const dsr::Scene scene = dsr::load_gltf(argv[1]);
    dsr::RenderSettings settings; // dsr render's defaults: ray-traced shadows, the specification's BRDF
    settings.width = 320;
    settings.height = 180;
    settings.aovs = {dsr::Layer::Z, dsr::Layer::N, dsr::Layer::Id};
    dsr::RenderStats stats;
    const dsr::RenderOutput image = dsr::render(scene, settings, stats);

    dsr::ExrOptions exr;
    exr.layers = settings.aovs;
    exr.scene_file = argv[1];
    dsr::write_exr(argv[2], image, exr);
    std::printf("%llu of %d pixels covered\n", static_cast<unsigned long long>(stats.counters["pixels_covered"]),
                settings.width * settings.height);
    return 0;
  } catch (const dsr::Error &e) { // bad input: one line naming the file, the object and the reason
    std::fprintf(stderr, "render_scene: %s\n", e.what());
    return 2;
  }
}
