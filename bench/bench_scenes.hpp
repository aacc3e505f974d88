// The benchmark scenes: the repository's third-party scenes by name (tests/scene_files.hpp), the
// default scene's room, and the generated atrium, written to the temp folder on first use.
#pragma once

#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "dsr/geometry_pass.hpp"
#include "dsr/lighting_pass.hpp"
#include "dsr/load_gltf.hpp"
#include "dsr/scene_info.hpp"
#include "scene_files.hpp"
#include "scene_gen/lcg.hpp"
#include "scene_gen/scene_gen.hpp"

namespace dsr::bench {

// The glTF file of benchmark scene `name`, or nothing when it is not there.
inline std::optional<std::filesystem::path> scene_file(const std::string &name) {
  if (name == "atrium") {
    const auto file = std::filesystem::temp_directory_path() / "dsr_bench" / "atrium.gltf";
    if (!std::filesystem::exists(file)) gen::write_atrium(file, 1, 1.0);
    return file;
  }
  if (name == "room") return std::filesystem::path(DSR_SOURCE_DIR) / "scenes/default/room.gltf";
  return test::find_scene(name);
}

// A loaded scene, its camera (the atrium's own, Igea's auto-framed) and the 1920x1080 G-buffer of
// the layers lighting reads, made once per process.
struct Frame {
  Scene scene;
  Camera camera;
  GBuffer gbuffer;
};

inline const Frame *frame(const std::string &name) {
  static std::map<std::string, std::unique_ptr<Frame>> cache;
  auto &slot = cache[name];
  if (!slot) {
    const auto file = scene_file(name);
    if (!file) return nullptr;
    slot = std::make_unique<Frame>();
    slot->scene = load_gltf(*file);
    RenderSettings s;
    s.width = 1920;
    s.height = 1080;
    if (name == "atrium") s.camera.gltf_camera = "0";
    slot->camera = make_camera(slot->scene, s.camera, s.width, s.height);
    GeometryCounters gc;
    render_gbuffer(slot->scene, slot->camera, raster_params(s), gbuffer_layers_needed(slot->scene, lighting_inputs({})),
                   slot->gbuffer, gc);
  }
  return slot.get();
}

// `count` point lights of intensity 1 at deterministic random places in the scene's bounds, with
// range = diagonal / 20, or, `unbounded`, with no range (every light then reaches every pixel).
inline std::vector<Light> point_lights(const Scene &scene, int count, bool unbounded = false) {
  std::vector<Light> out;
  const glm::vec3 lo = scene.bounds.min, hi = scene.bounds.max;
  gen::Lcg lcg{5};
  auto rnd = [&] { return lcg.uniform(); };
  for (int i = 0; i < count; ++i) {
    Light l;
    l.position = lo + glm::vec3(rnd(), rnd(), rnd()) * (hi - lo);
    l.intensity = 1.0f;
    if (!unbounded) l.range = glm::length(hi - lo) / 20.0f;
    out.push_back(l);
  }
  return out;
}

} // namespace dsr::bench
