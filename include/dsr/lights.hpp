// The lights a render uses: the scene's KHR_lights_punctual lights, a lights file, or dsr's
// default light (docs/design.md §5).
#pragma once

#include <filesystem>
#include <optional>
#include <vector>

#include "dsr/camera.hpp"
#include "dsr/limits.hpp"
#include "dsr/scene.hpp"
#include "dsr/settings.hpp"

namespace dsr {

// Reads {"lights": [{type, color, intensity, range, position, direction, innerConeAngle,
// outerConeAngle}, ...]} in world space; throws dsr::Error naming the file, the light and the field.
// The file's parsed size counts against `max_memory` before it is read.
std::vector<Light> read_lights_file(const std::filesystem::path &file, uint64_t max_memory = MemoryLimits{}.max_memory);

// A GPU test harness's view in one file: {"width", "height" (optional), "camera": {"position",
// "target", "up" (default 0,1,0), "yfov_deg", "near", "far" (optional)} or {"view", "projection"
// (16 numbers each, column-major), "clip": "opengl" or "direct3d"}, "lights": [...] as a lights
// file}: a right-handed camera, world space.
struct HarnessSetup {
  std::optional<int> width, height;
  CameraRequest camera;
  std::vector<Light> lights;
};

// Throws dsr::Error naming the file and the field that is missing or wrong.
HarnessSetup read_setup_file(const std::filesystem::path &file, uint64_t max_memory = MemoryLimits{}.max_memory);

// A camera object of a setup file, as JSON text (a batch manifest's camera entry); `where` names
// it in errors.
CameraRequest read_camera_json(const std::string &text, const std::string &where);

// The default light: directional, from over the camera's right shoulder (its direction is
// normalize(forward - 0.8 up - 0.4 right) in the camera's frame), illuminance pi lux, so that a
// white Lambertian surface facing it has radiance 1.
Light default_light(const Camera &camera);

struct LightList {
  std::vector<Light> lights;
  bool default_added = false;
};

// Scene lights, plus or replaced by `file_lights`; the default light when that leaves none and
// no lights file replaced them (an empty replacing file means: lit by emission only).
LightList resolve_lights(const Scene &scene, const Camera &camera, const std::vector<Light> *file_lights,
                         LightsMode mode);

} // namespace dsr
