#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "app/commands.hpp"
#include "app/printable.hpp"
#include "app/render_options.hpp"
#include "dsr/load_gltf.hpp"
#include "dsr/scene_info.hpp"

namespace dsr::app {
namespace {

struct InfoArgs {
  std::string scene_file;
  std::optional<int> scene;
  bool json = false;
  std::string asset_root;
  bool allow_outside_files = false;
};

// When a render of the scene loads OpenImageIO (libdsr_image_io.so, 0.3-0.5 s of start-up): to
// decode its texture images, or to write a PNG.
std::string openimageio_use(const SceneInfo &info) {
  return info.images > 0 ? "loaded: decodes " + std::to_string(info.images) + " texture image(s)"
                         : "not loaded, unless a PNG is written (--png)";
}

nlohmann::ordered_json to_json(const SceneInfo &info, const Scene &scene) {
  nlohmann::ordered_json j;
  j["file"] = scene.file;
  j["scene"] = scene.scene_index;
  j["scenes"] = info.scenes;
  j["triangles"] = info.triangles;
  j["primitives"] = info.primitives;
  j["instances"] = info.instances;
  j["materials"] = info.materials;
  j["textures"] = info.textures;
  j["images"] = info.images;
  j["lights"] = info.lights;
  j["cameras"] = info.cameras;
  if (info.bounds.empty()) {
    j["bounds"] = nullptr;
  } else {
    j["bounds"] = {{"min", {info.bounds.min.x, info.bounds.min.y, info.bounds.min.z}},
                   {"max", {info.bounds.max.x, info.bounds.max.y, info.bounds.max.z}}};
  }
  j["extensions_used"] = info.extensions_used;
  j["extensions_required"] = info.extensions_required;
  j["extensions_ignored"] = ignored_extensions(scene);
  j["stages"] = info.stages;
  j["openimageio"] = openimageio_use(info);
  j["gbuffer_planes"] = info.planes.to_string();
  const LoadCounters &c = scene.counters;
  j["skipped"] = {{"point_primitives", c.point_primitives_skipped},
                  {"line_primitives", c.line_primitives_skipped},
                  {"nonfinite_triangles", c.nonfinite_triangles_dropped},
                  {"normal_maps_without_tangents", c.normal_maps_without_tangents}};
  return j;
}

std::string join(const std::vector<std::string> &v) {
  std::string out;
  for (const auto &s : v)
    out += (out.empty() ? "" : ", ") + printable(s);
  return out.empty() ? "(none)" : out;
}

int run_info(const InfoArgs &args) {
  LoadOptions load;
  load.scene = args.scene;
  if (!args.asset_root.empty()) load.asset_root = args.asset_root;
  load.allow_outside_files = args.allow_outside_files;
  const Scene scene = load_gltf(args.scene_file, load);
  report_ignored_extensions(scene, std::cerr);
  const SceneInfo info = describe_scene(scene);
  if (args.json) {
    std::cout << to_json(info, scene).dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << '\n';
    return 0;
  }
  std::cout << printable(scene.file) << " (scene " << scene.scene_index << " of " << info.scenes << ")\n"
            << "  triangles   " << info.triangles << "\n"
            << "  primitives  " << info.primitives << "\n"
            << "  instances   " << info.instances << "\n"
            << "  materials   " << info.materials << "\n"
            << "  textures    " << info.textures << " (" << info.images << " images)\n"
            << "  lights      " << info.lights << "\n"
            << "  cameras     " << info.cameras << "\n";
  if (!info.bounds.empty())
    std::cout << "  bounds      [" << info.bounds.min.x << ", " << info.bounds.min.y << ", " << info.bounds.min.z
              << "] .. [" << info.bounds.max.x << ", " << info.bounds.max.y << ", " << info.bounds.max.z << "]\n";
  std::cout << "  extensions  used: " << join(info.extensions_used) << "; required: " << join(info.extensions_required)
            << "; ignored: " << join(ignored_extensions(scene)) << "\n"
            << "  stages      " << join(info.stages) << "\n"
            << "  G-buffer    " << info.planes.to_string() << "\n"
            << "  OpenImageIO " << openimageio_use(info) << "\n";
  const LoadCounters &c = scene.counters;
  if (c.point_primitives_skipped || c.line_primitives_skipped || c.nonfinite_triangles_dropped)
    std::cout << "  skipped     " << c.point_primitives_skipped << " point and " << c.line_primitives_skipped
              << " line primitives, " << c.nonfinite_triangles_dropped << " non-finite triangles\n";
  return 0;
}

} // namespace

std::function<int()> add_info_command(CLI::App &cli) {
  auto args = std::make_shared<InfoArgs>();
  CLI::App *cmd = cli.add_subcommand("info", "Print what a glTF scene holds and what rendering it needs");
  cmd->add_option("scene", args->scene_file, "glTF file (.gltf or .glb)")->required();
  cmd->add_option("--scene", args->scene, "glTF scene index (default: the file's default scene)");
  cmd->add_flag("--json", args->json, "print JSON for scripts");
  cmd->add_option("--asset-root", args->asset_root,
                  "buffer and image URIs may resolve inside this folder (default: the glTF file's own)");
  cmd->add_flag("--allow-outside-files", args->allow_outside_files,
                "let buffer and image URIs name files anywhere (absolute paths, ../, symlinks out)");
  return [args] { return run_info(*args); };
}

} // namespace dsr::app
