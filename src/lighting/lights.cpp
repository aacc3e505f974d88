#include "dsr/lights.hpp"

#include <cmath>
#include <fstream>

#include <nlohmann/json.hpp>

#include "dsr/error.hpp"
#include "dsr/shading.hpp"
#include "limits/json_depth.hpp"
#include "limits/memory_budget.hpp"

namespace dsr {
namespace {

glm::vec3 vec3_field(const nlohmann::json &j, const char *key, glm::vec3 fallback, const std::string &where) {
  if (!j.contains(key)) return fallback;
  const auto &v = j[key];
  if (!v.is_array() || v.size() != 3 || !v[0].is_number() || !v[1].is_number() || !v[2].is_number())
    throw Error(where, std::string("'") + key + "' must be an array of 3 numbers");
  const glm::vec3 out{v[0].get<float>(), v[1].get<float>(), v[2].get<float>()};
  if (!std::isfinite(out.x) || !std::isfinite(out.y) || !std::isfinite(out.z))
    throw Error(where, std::string("'") + key + "' must be finite (as a float)");
  return out;
}

glm::vec3 required_vec3(const nlohmann::json &j, const char *key, const std::string &where) {
  if (!j.contains(key)) throw Error(where, std::string("'") + key + "' is missing");
  return vec3_field(j, key, glm::vec3(0.0f), where);
}

// What a parsed JSON file and the lights made from it hold per byte of its text: measured 10
// (a 10 MB file of 100,000 lights raised a render's peak memory by 100 MB), with a margin.
constexpr uint64_t kJsonBytesPerTextByte = 16;

nlohmann::json read_json(const std::filesystem::path &file, const char *what, uint64_t max_memory) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) throw Error(file.string(), std::string("cannot open the ") + what);
  const uint64_t size = std::filesystem::file_size(file, ec);
  if (size > max_memory / kJsonBytesPerTextByte)
    throw Error(file.string(), std::string("a ") + what + " of " + format_bytes(size) + " needs about " +
                                   std::to_string(kJsonBytesPerTextByte) +
                                   " times that in memory, more than max_memory " + format_bytes(max_memory) +
                                   ": not read");
  std::ifstream in(file, std::ios::binary);
  if (!in) throw Error(file.string(), std::string("cannot open the ") + what);
  const std::string text((std::istreambuf_iterator<char>(in)), {});
  check_json_depth(text, file.string());
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception &e) {
    throw Error(file.string(), std::string("not valid JSON: ") + e.what());
  }
}

float number_field(const nlohmann::json &j, const char *key, float fallback, const std::string &where) {
  if (!j.contains(key)) return fallback;
  if (!j[key].is_number()) throw Error(where, std::string("'") + key + "' must be a number");
  const float v = j[key].get<float>();
  if (!std::isfinite(v)) throw Error(where, std::string("'") + key + "' must be finite");
  return v;
}

} // namespace

namespace {

std::vector<Light> parse_lights(const nlohmann::json &j, const std::filesystem::path &file) {
  if (!j.is_object() || !j.contains("lights") || !j["lights"].is_array())
    throw Error(file.string(), "expected {\"lights\": [...]}");
  std::vector<Light> out;
  for (size_t i = 0; i < j["lights"].size(); ++i) {
    const auto &l = j["lights"][i];
    const std::string where = file.string() + ": lights[" + std::to_string(i) + "]";
    if (!l.is_object()) throw Error(where, "must be an object");
    Light light;
    const std::string type = l.value("type", std::string());
    if (type == "point")
      light.type = LightType::Point;
    else if (type == "spot")
      light.type = LightType::Spot;
    else if (type == "directional")
      light.type = LightType::Directional;
    else
      throw Error(where, "'type' must be point, spot or directional");
    light.name = l.value("name", "lights file " + std::to_string(i));
    light.color = vec3_field(l, "color", glm::vec3(1.0f), where);
    if (!(glm::min(light.color.x, glm::min(light.color.y, light.color.z)) >= 0.0f))
      throw Error(where, "'color' must not be negative");
    light.intensity = number_field(l, "intensity", 1.0f, where);
    if (!(light.intensity >= 0.0f)) throw Error(where, "'intensity' must not be negative");
    if (l.contains("range")) {
      light.range = number_field(l, "range", 0.0f, where);
      if (!(*light.range > 0.0f)) throw Error(where, "'range' must be positive");
    }
    light.position = vec3_field(l, "position", glm::vec3(0.0f), where);
    const glm::vec3 direction = vec3_field(l, "direction", glm::vec3(0.0f, 0.0f, -1.0f), where);
    if (!(glm::length(direction) > 0.0f)) throw Error(where, "'direction' must not be zero");
    light.direction = glm::normalize(direction);
    light.inner_cone_angle = number_field(l, "innerConeAngle", 0.0f, where);
    light.outer_cone_angle = number_field(l, "outerConeAngle", 0.785398163f, where);
    if (!(light.inner_cone_angle >= 0.0f && light.inner_cone_angle < light.outer_cone_angle &&
          light.outer_cone_angle <= 1.5707964f))
      throw Error(where, "cone angles need 0 <= innerConeAngle < outerConeAngle <= pi/2");
    out.push_back(light);
  }
  return out;
}

} // namespace

std::vector<Light> read_lights_file(const std::filesystem::path &file, uint64_t max_memory) {
  return parse_lights(read_json(file, "lights file", max_memory), file);
}

namespace {

// A camera object of a setup file or a batch manifest: look-at {position, target, up, yfov_deg,
// near, far} or matrices {view, projection, clip}.
CameraRequest parse_camera(const nlohmann::json &c, const std::string &where) {
  if (!c.is_object()) throw Error(where, "must be an object");
  CameraRequest camera;
  if (c.contains("view") || c.contains("projection")) { // a camera given as matrices
    const auto matrix = [&](const char *key) {
      if (!c.contains(key)) throw Error(where, std::string("'") + key + "' is missing (view goes with projection)");
      const auto &m = c[key];
      if (!m.is_array() || m.size() != 16)
        throw Error(where, std::string("'") + key + "' must be 16 numbers, column-major");
      glm::mat4 out;
      for (int k = 0; k < 16; ++k) {
        const float v = m[size_t(k)].is_number() ? m[size_t(k)].get<float>() : NAN;
        if (!std::isfinite(v)) throw Error(where, std::string("'") + key + "' must be 16 finite numbers");
        out[k / 4][k % 4] = v;
      }
      return out;
    };
    const std::string clip = c.value("clip", std::string());
    if (clip != "opengl" && clip != "direct3d")
      throw Error(
          where,
          "'clip' must say the projection's clip space: \"opengl\" (z in [-w, w]) or \"direct3d\" (z in [0, w])");
    camera.view = matrix("view");
    const glm::mat4 projection = matrix("projection");
    camera.projection = clip == "opengl" ? opengl_to_d3d_clip(projection) : projection;
    try {
      (void)camera_from_matrices(*camera.view, *camera.projection);
    } catch (const Error &e) {
      throw Error(where, e.what());
    }
    return camera;
  }
  camera.eye = required_vec3(c, "position", where);
  camera.target = required_vec3(c, "target", where);
  camera.up = vec3_field(c, "up", glm::vec3(0.0f, 1.0f, 0.0f), where);
  if (!c.contains("yfov_deg")) throw Error(where, "'yfov_deg' is missing");
  camera.yfov_degrees = number_field(c, "yfov_deg", 45.0f, where);
  if (!(camera.yfov_degrees > 0.0f && camera.yfov_degrees < 180.0f))
    throw Error(where, "'yfov_deg' must be in (0, 180)");
  if (c.contains("near")) camera.znear = number_field(c, "near", 0.0f, where);
  if (c.contains("far")) camera.zfar = number_field(c, "far", 0.0f, where);
  if (camera.znear && !(*camera.znear > 0.0f)) throw Error(where, "'near' must be positive");
  if (camera.znear && camera.zfar && !(*camera.zfar > *camera.znear))
    throw Error(where, "'far' must be greater than 'near'");
  if (*camera.eye == *camera.target) throw Error(where, "'position' and 'target' are the same point");
  return camera;
}

} // namespace

HarnessSetup read_setup_file(const std::filesystem::path &file, uint64_t max_memory) {
  const nlohmann::json j = read_json(file, "setup file", max_memory);
  HarnessSetup setup;
  if (!j.is_object()) throw Error(file.string(), "expected an object with 'camera' and 'lights'");
  for (const char *key : {"width", "height"})
    if (j.contains(key)) {
      if (!j[key].is_number_integer() || j[key].get<int64_t>() < 1 || j[key].get<int64_t>() > 16384)
        throw Error(file.string() + ": " + key, "must be a whole number in [1, 16384]");
      (key[0] == 'w' ? setup.width : setup.height) = j[key].get<int>();
    }
  if (!j.contains("camera") || !j["camera"].is_object()) throw Error(file.string(), "'camera' is missing");
  setup.camera = parse_camera(j["camera"], file.string() + ": camera");
  setup.lights = parse_lights(j, file);
  return setup;
}

CameraRequest read_camera_json(const std::string &text, const std::string &where) {
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded()) throw Error(where, "is not valid JSON");
  return parse_camera(j, where);
}

Light default_light(const Camera &camera) {
  const glm::mat4 to_world = glm::inverse(camera.world_to_camera);
  const glm::vec3 right = glm::normalize(glm::vec3(to_world[0]));
  const glm::vec3 up = glm::normalize(glm::vec3(to_world[1]));
  const glm::vec3 forward = -glm::normalize(glm::vec3(to_world[2]));
  Light l;
  l.name = "dsr default light";
  l.type = LightType::Directional;
  l.intensity = kPi<float>;
  l.direction = glm::normalize(forward - 0.8f * up - 0.4f * right);
  return l;
}

LightList resolve_lights(const Scene &scene, const Camera &camera, const std::vector<Light> *file_lights,
                         LightsMode mode) {
  LightList out;
  if (!file_lights || mode == LightsMode::Add) out.lights = scene.lights;
  if (file_lights) out.lights.insert(out.lights.end(), file_lights->begin(), file_lights->end());
  const bool replaced = file_lights && mode == LightsMode::Replace;
  if (out.lights.empty() && !replaced) {
    out.lights.push_back(default_light(camera));
    out.default_added = true;
  }
  return out;
}

} // namespace dsr
