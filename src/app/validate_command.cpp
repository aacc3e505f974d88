#include <fstream>
#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>

#include "app/commands.hpp"
#include "app/render_options.hpp"
#include "dsr/error.hpp"
#include "dsr/load_gltf.hpp"
#include "dsr/output.hpp"
#include "dsr/validate.hpp"
#include "output/atomic_file.hpp"
#include "output/output_paths.hpp"
#include "util/thread_arena.hpp"

namespace dsr::app {
namespace {

struct ValidateArgs {
  RenderArgs render;
  std::string report_file, mask_file;
};

int run_validate(const ValidateArgs &args) {
  refuse_clobbering({{"--report", args.report_file}, {"--mask", args.mask_file}},
                    {{"the scene", args.render.scene_file},
                     {"the lights file", args.render.lights_file},
                     {"the setup file", args.render.setup_file}});
  const ParsedRender parsed = to_settings(args.render);
  const RenderSettings &settings = parsed.settings;
  const Scene scene = load_gltf(args.render.scene_file, load_options(args.render));
  report_ignored_extensions(scene, std::cerr);
  ThreadArena arena(settings.threads);
  ValidationReport report;
  arena.execute([&] {
    RaySceneStats ray_stats;
    const RayScene rays(scene, ray_stats);
    report = validate(scene, settings, rays, parsed.lights ? &*parsed.lights : nullptr);
  });
  std::cout << args.render.scene_file << " at " << report.width << "x" << report.height << ": "
            << (report.passed() ? "PASSED" : "FAILED") << "\n"
            << "  pixels: " << report.agree << " agree (" << report.both_sky << " sky), " << report.edge
            << " differ at an edge, " << report.interior << " differ in the interior\n"
            << "  max relative depth error " << report.max_relative_depth_error << ", " << report.depth_over_tolerance
            << " over tolerance\n"
            << "  max normal angle: Ng " << report.max_ng_angle_deg << " deg, N " << report.max_n_angle_deg << " deg; "
            << report.normal_over_tolerance << " over tolerance; " << report.n_not_compared
            << " normal-mapped pixels not compared\n"
            << "  beauty on agreeing pixels: max relative difference " << report.max_beauty_relative_error
            << " (untextured), " << report.max_beauty_relative_error_textured << " (textured), mean "
            << report.mean_beauty_relative_error << " (reported, not checked)\n"
            << "  CPU: rasterizer " << report.raster_cpu_ms << " ms, ray casting " << report.ray_cpu_ms << " ms\n";
  if (!args.report_file.empty()) write_text_atomically(args.report_file, report.to_json());
  if (!args.mask_file.empty()) {
    const size_t n = report.classes.size();
    std::vector<float> agree(n), edge(n), interior(n);
    for (size_t i = 0; i < n; ++i) {
      agree[i] = report.classes[i] == PixelClass::Agree ? 1.0f : 0.0f;
      edge[i] = report.classes[i] == PixelClass::Edge ? 1.0f : 0.0f;
      interior[i] = report.classes[i] == PixelClass::Interior ? 1.0f : 0.0f;
    }
    write_exr_channels(args.mask_file, report.width, report.height,
                       {{"agree", agree.data()},
                        {"edge", edge.data()},
                        {"interior", interior.data()},
                        {"depth_error", report.depth_error.data()}});
  }
  return report.passed() ? 0 : 1;
}

} // namespace

std::function<int()> add_validate_command(CLI::App &cli) {
  auto args = std::make_shared<ValidateArgs>();
  CLI::App *cmd = cli.add_subcommand("validate", "Check the rasterizer against Embree ray casting: one primary ray "
                                                 "per pixel centre; exit 1 if an interior pixel disagrees or an "
                                                 "error exceeds its tolerance.");
  add_view_options(cmd, &args->render);
  add_lights_options(cmd, &args->render);
  cmd->add_option("--report", args->report_file, "write the comparison as JSON");
  cmd->add_option("--mask", args->mask_file, "write an EXR with a layer per pixel class (agree, edge, interior)");
  return [args] { return run_validate(*args); };
}

} // namespace dsr::app
