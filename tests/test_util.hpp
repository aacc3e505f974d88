// Helpers of dsr's tests: the repository's scenes, and scenes built in code.
#pragma once

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <sys/wait.h>

#include <gtest/gtest.h>

#include "dsr/camera.hpp"
#include "dsr/geometry_pass.hpp"
#include "dsr/lights.hpp"
#include "dsr/render.hpp"
#include "dsr/scene.hpp"
#include "dsr/settings.hpp"
#include "scene_files.hpp"
#include "util/thread_arena.hpp"

namespace dsr::test {

// The glTF file of scene `name` (scene_files.hpp); a test fails, not skips, when it is missing.
inline std::filesystem::path scene_file(const std::string &name) {
  const auto file = find_scene(name);
  if (!file) ADD_FAILURE() << "scene " << name << " not found under scenes/ or $DSR_SCENES";
  return file.value_or(std::filesystem::path(name));
}

// `dsr ARGS` with stderr to `err`: its exit status (-1 when it did not exit).
inline int run_dsr(const std::string &args, const std::filesystem::path &err) {
  const int status = std::system((std::string(DSR_CLI) + " " + args + " 2> " + err.string()).c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// A file's bytes.
inline std::string slurp(const std::filesystem::path &file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

// The committed inputs a fuzzer once failed on (fuzz/regression/KIND, see tools/fuzz.sh), in name order.
inline std::vector<std::filesystem::path> fuzz_regression_inputs(const std::string &kind) {
  std::vector<std::filesystem::path> files;
  for (const auto &entry :
       std::filesystem::directory_iterator(std::string(DSR_SOURCE_DIR) + "/fuzz/regression/" + kind))
    files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  return files;
}

inline std::filesystem::path temp_dir(const std::string &name) {
  const auto dir = std::filesystem::temp_directory_path() / ("dsr_test_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return dir;
}

// A scene of one primitive with one instance at `world`, material 0 (`double_sided` as given).
inline Scene make_scene(std::vector<glm::vec3> positions, std::vector<uint32_t> indices, bool double_sided = false,
                        glm::mat4 world = glm::mat4(1.0f)) {
  Scene s;
  Primitive p;
  p.positions = std::move(positions);
  p.indices = std::move(indices);
  p.material = 0;
  for (const auto &v : p.positions)
    p.bounds.extend(v);
  s.primitives.push_back(std::move(p));
  Material m;
  m.double_sided = double_sided;
  s.materials.push_back(m);
  s.instances.push_back(make_instance(world, 0, -1, s.primitives[0].bounds));
  s.bounds = s.instances[0].world_bounds;
  return s;
}

// A camera whose world x, y are window pixel coordinates (y down) and z is window depth:
// rasterization tests then state their triangles directly in window space.
inline Camera window_camera(int width, int height) {
  Camera c;
  c.world_to_camera = glm::mat4(1.0f);
  glm::mat4 p(1.0f);
  p[0][0] = 2.0f / float(width);
  p[3][0] = -1.0f;
  p[1][1] = -2.0f / float(height);
  p[3][1] = 1.0f;
  c.projection = p;
  c.type = ProjectionType::Orthographic;
  c.znear = 0.0f;
  c.zfar = 1.0f;
  c.source = "test window camera";
  return c;
}

// Settings with the lights given beside the scene, as --lights gives them (render() takes them in
// RenderResources): for tests whose helpers make both. test::render renders with both.
struct LitSettings : RenderSettings {
  LitSettings() = default;
  LitSettings(const RenderSettings &s) : RenderSettings(s) {}
  std::optional<std::vector<Light>> lights;
};

inline RenderOutput render(const Scene &scene, const LitSettings &s, RenderStats &stats) {
  return dsr::render(scene, s, stats, {s.lights ? &*s.lights : nullptr});
}

inline RenderSettings settings(int width, int height, int tile = 16) {
  RenderSettings s;
  s.width = width;
  s.height = height;
  s.raster_tile = tile;
  return s;
}

// The "every SIMD target" tests compare the targets this CPU runs, so on a CPU with one of them
// (AVX2 without AVX-512) they skip; DSR_REQUIRE_SIMD_TARGETS=2 makes that a failure, for machines
// that are meant to check both.
inline int required_simd_targets() {
  const char *value = std::getenv("DSR_REQUIRE_SIMD_TARGETS");
  return value ? std::atoi(value) : 0;
}

#define DSR_NEED_TWO_SIMD_TARGETS(count, name)                                                                         \
  if ((count) < 2) {                                                                                                   \
    if (::dsr::test::required_simd_targets() >= 2)                                                                     \
      FAIL() << "DSR_REQUIRE_SIMD_TARGETS asks for 2 SIMD targets; this CPU runs " << (count) << " (" << (name)        \
             << ")";                                                                                                   \
    GTEST_SKIP() << "this CPU supports one SIMD target only (" << (name) << ")";                                       \
  }

// The geometry pass alone, on s.threads worker threads (0: all).
inline GBuffer rasterize(const Scene &scene, const Camera &camera, const RenderSettings &s, LayerSet layers,
                         GeometryCounters *counters_out = nullptr) {
  GBuffer gb;
  GeometryCounters counters;
  ThreadArena arena(s.threads);
  arena.execute([&] { render_gbuffer(scene, camera, raster_params(s), layers, gb, counters); });
  if (counters_out) *counters_out = counters;
  return gb;
}

} // namespace dsr::test
