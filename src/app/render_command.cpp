#include <iostream>
#include <memory>
#include <sstream>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "app/commands.hpp"
#include "app/render_options.hpp"
#include "dsr/error.hpp"
#include "dsr/lights.hpp"
#include "dsr/load_gltf.hpp"
#include "dsr/output.hpp"
#include "dsr/render.hpp"

namespace dsr::app {
namespace {

void render_to_files(const RenderArgs &args, RenderStats &stats) {
  StageTimer total(stats, "total");
  const RenderSettings settings = to_settings(args);
  Scene scene;
  {
    StageTimer timer(stats, "load");
    LoadOptions load;
    load.scene = args.scene;
    scene = load_gltf(args.scene_file, load);
  }
  RenderOutput out = render(scene, settings, stats);
  if (out.camera.source == "auto-framed")
    std::cerr << "dsr: no camera given: framing the scene's bounds from the default direction\n";
  if (out.lights.default_added)
    std::cerr << "dsr: no lights in the scene or on the command line: using the default directional light "
                 "(pi lux from over the camera's right shoulder)\n";
  StageTimer timer(stats, "write");
  ExrOptions exr;
  exr.half_beauty = settings.half;
  exr.layers = settings.aovs;
  exr.scene_file = args.scene_file;
  exr.settings_json = settings_json(args, settings);
  exr.beauty_note = std::string("lit: ") + (settings.lighting.mix == MaterialMix::Simplified ? "simplified" : "spec") +
                    " BRDF, " + std::to_string(out.lights.lights.size()) + " light(s), " +
                    (settings.lighting.shadows ? "ray-traced shadows" : "unshadowed") + ", emission" +
                    (settings.lighting.ambient != glm::vec3(0.0f) ? ", ambient x occlusion" : "");
  write_exr(args.output, out, exr);
  if (!args.png_file.empty()) write_png_preview(args.png_file, out.beauty);
}

int run_render(const RenderArgs &args) {
  RenderStats stats;
  render_to_files(args, stats);
  if (!args.stats_file.empty()) write_stats_json(args.stats_file, stats);
  return 0;
}

} // namespace

std::function<int()> add_render_command(CLI::App &cli) {
  auto args = std::make_shared<RenderArgs>();
  CLI::App *cmd = cli.add_subcommand("render", "Render a glTF scene to a multi-layer EXR: the lit beauty (RGBA, "
                                               "ray-traced shadows) and the G-buffer layers asked for.");
  add_view_options(cmd, args.get());
  cmd->add_option("-o,--output", args->output, "output EXR file")->required();
  cmd->add_option("--aov", args->aov, "G-buffer layers to write: all, or a list such as Z,N,albedo,id");
  cmd->add_flag("--half", args->half, "write the beauty as half floats");
  cmd->add_option("--stats", args->stats_file, "write timings and counters as JSON");
  cmd->add_option("--png", args->png_file, "write an sRGB PNG preview of the beauty");
  add_lighting_options(cmd, args.get());
  return [args] { return run_render(*args); };
}

} // namespace dsr::app
