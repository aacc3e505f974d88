#include "dsr/camera.hpp"

#include <cmath>
#include <limits>

#include <glm/gtc/matrix_transform.hpp>

#include "dsr/error.hpp"
#include "dsr/shading.hpp"

namespace dsr {

glm::vec3 Camera::eye() const { return glm::vec3(glm::inverse(world_to_camera)[3]); }

float Camera::view_depth(float d) const {
  // Window z = (P22 zv + P32) / (P23 zv + P33) solved for the camera-space zv; depth is -zv.
  const glm::mat4 &p = projection;
  return -(d * p[3][3] - p[3][2]) / (p[2][2] - d * p[2][3]);
}

glm::vec3 auto_frame_direction() {
  const float yaw = glm::radians(30.0f), pitch = glm::radians(20.0f);
  return glm::vec3(std::sin(yaw) * std::cos(pitch), std::sin(pitch), std::cos(yaw) * std::cos(pitch));
}

// Direct3D-style projection: camera looks down -Z, clip z = 0 at the near plane and z = w at the
// far plane (reversed: z = w at near, 0 at far); zfar = infinity gives the infinite projection.
glm::mat4 perspective_d3d(float yfov, float aspect, float n, float f, bool reversed_z) {
  const float t = 1.0f / std::tan(0.5f * yfov);
  glm::mat4 m(0.0f);
  m[0][0] = t / aspect;
  m[1][1] = t;
  m[2][3] = -1.0f;
  if (std::isinf(f)) {
    m[2][2] = reversed_z ? 0.0f : -1.0f;
    m[3][2] = reversed_z ? n : -n;
  } else if (reversed_z) {
    m[2][2] = n / (f - n);
    m[3][2] = n * f / (f - n);
  } else {
    m[2][2] = f / (n - f);
    m[3][2] = n * f / (n - f);
  }
  return m;
}

glm::mat4 orthographic_d3d(float xmag, float ymag, float n, float f, bool reversed_z) {
  glm::mat4 m(1.0f);
  m[0][0] = 1.0f / xmag;
  m[1][1] = 1.0f / ymag;
  if (reversed_z) {
    m[2][2] = 1.0f / (f - n);
    m[3][2] = f / (f - n);
  } else {
    m[2][2] = -1.0f / (f - n);
    m[3][2] = -n / (f - n);
  }
  return m;
}

namespace {

const SceneCamera &find_gltf_camera(const Scene &scene, const std::string &key) {
  char *end = nullptr;
  const long index = std::strtol(key.c_str(), &end, 10);
  if (!key.empty() && *end == '\0') {
    if (index < 0 || size_t(index) >= scene.cameras.size())
      throw Error(scene.file, "camera.gltf_camera " + key + ": the scene places " +
                                  std::to_string(scene.cameras.size()) + " camera(s)");
    return scene.cameras[size_t(index)];
  }
  for (const SceneCamera &c : scene.cameras)
    if (c.name == key || c.node_name == key) return c;
  throw Error(scene.file, "camera.gltf_camera '" + key + "': no camera or camera node of that name");
}

struct Sphere {
  glm::vec3 center{0.0f};
  float radius = 1.0f;
};

Sphere bounding_sphere(const Scene &scene) {
  if (scene.bounds.empty()) return {};
  const glm::vec3 c = 0.5f * (scene.bounds.min + scene.bounds.max);
  return {c, std::max(0.5f * glm::length(scene.bounds.max - scene.bounds.min), 1e-6f)};
}

// Near and far that enclose the scene's bounding sphere as seen from `eye` along `forward`.
std::pair<float, float> enclosing_depth_range(const Sphere &s, glm::vec3 eye, glm::vec3 forward) {
  const float center_depth = glm::dot(s.center - eye, forward);
  const float far = std::max(center_depth + s.radius, s.radius) * 1.01f;
  const float near = std::max(0.99f * (center_depth - s.radius), far * 1e-5f);
  return {near, far};
}

} // namespace

glm::mat4 opengl_to_d3d_clip(const glm::mat4 &opengl_projection) {
  glm::mat4 half_z(1.0f); // column-major: row 2 becomes 0.5 z + 0.5 w
  half_z[2][2] = 0.5f;
  half_z[3][2] = 0.5f;
  return half_z * opengl_projection;
}

// A camera from its matrices: depth d = (P22 z + P32) / w at view depth z; perspective when w
// depends on z (P23 = -1), orthographic when P33 = 1. Near and far are where d is 0 and 1, or
// 1 and 0 for reversed-Z.
Camera camera_from_matrices(const glm::mat4 &view, const glm::mat4 &p) {
  Camera cam;
  cam.world_to_camera = view;
  cam.projection = p;
  cam.source = "setup matrices";
  const double p22 = p[2][2], p32 = p[3][2];
  double at0, at1; // view distance where depth is 0 and where it is 1
  if (p[2][3] != 0.0f && p[3][3] == 0.0f) {
    if (p[2][3] != -1.0f || p[0][3] != 0.0f || p[1][3] != 0.0f)
      throw Error("camera projection", "a perspective projection needs w = -z (column 2 row 3 = -1)");
    cam.type = ProjectionType::Perspective;
    at0 = p22 != 0.0 ? p32 / p22 : std::numeric_limits<double>::infinity();
    at1 = p22 != -1.0 ? p32 / (1.0 + p22) : std::numeric_limits<double>::infinity();
  } else if (p[2][3] == 0.0f && p[3][3] == 1.0f && p[0][3] == 0.0f && p[1][3] == 0.0f) {
    cam.type = ProjectionType::Orthographic;
    if (p22 == 0.0) throw Error("camera projection", "maps every depth to one value");
    at0 = p32 / p22;
    at1 = (p32 - 1.0) / p22;
  } else {
    throw Error("camera projection", "is neither a perspective nor an orthographic projection");
  }
  cam.reversed_z = at1 < at0;
  cam.znear = float(std::min(at0, at1));
  cam.zfar = float(std::max(at0, at1));
  if (!(cam.znear >= 0.0f && cam.zfar > cam.znear) || (cam.type == ProjectionType::Perspective && !(cam.znear > 0.0f)))
    throw Error("camera projection", "its near and far planes are not 0 < near < far (read from the matrix)");
  return cam;
}

Camera make_camera(const Scene &scene, const CameraRequest &request, int width, int height) {
  if (request.view && request.projection) return camera_from_matrices(*request.view, *request.projection);
  const float aspect = float(width) / float(height);
  Camera cam;
  cam.reversed_z = request.reversed_z;
  if (request.gltf_camera) {
    const SceneCamera &c = find_gltf_camera(scene, *request.gltf_camera);
    cam.world_to_camera = glm::inverse(c.camera_to_world);
    cam.type = c.type;
    cam.znear = request.znear.value_or(c.znear);
    cam.zfar = request.zfar.value_or(c.zfar.value_or(std::numeric_limits<float>::infinity()));
    cam.source = "glTF camera '" + c.name + "'";
    if (c.type == ProjectionType::Orthographic) {
      cam.projection = orthographic_d3d(c.xmag, c.ymag, cam.znear, cam.zfar, cam.reversed_z);
    } else {
      cam.projection = perspective_d3d(c.yfov, aspect, cam.znear, cam.zfar, cam.reversed_z);
    }
    return cam;
  }
  const Sphere sphere = bounding_sphere(scene);
  const float yfov = glm::radians(request.yfov_degrees);
  if (!(yfov > 0.0f && yfov < kPi<float>)) throw Error("camera.yfov_degrees", "must be in (0, 180) degrees");
  glm::vec3 eye, target;
  if (request.eye) {
    if (!request.target) throw Error("camera.eye", "needs camera.target");
    eye = *request.eye;
    target = *request.target;
    cam.source = "command line";
  } else {
    // Fit the bounding sphere in the narrower of the two fields of view.
    const float half_fov = 0.5f * std::min(yfov, 2.0f * std::atan(std::tan(0.5f * yfov) * aspect));
    target = sphere.center;
    eye = sphere.center + auto_frame_direction() * (sphere.radius / std::sin(half_fov));
    cam.source = "auto-framed";
    cam.auto_framed = true;
  }
  const glm::vec3 forward = target - eye;
  if (!(glm::length(forward) > 0.0f)) throw Error("camera.eye/camera.target", "eye and target coincide");
  if (!(glm::length(glm::cross(forward, request.up)) > 0.0f))
    throw Error("camera.up", "is parallel to the view direction");
  cam.world_to_camera = glm::lookAtRH(eye, target, request.up);
  const auto [near, far] = enclosing_depth_range(sphere, eye, glm::normalize(forward));
  cam.znear = request.znear.value_or(near);
  cam.zfar = request.zfar.value_or(far);
  if (!(cam.znear > 0.0f && cam.zfar > cam.znear)) throw Error("camera.znear/camera.zfar", "need 0 < near < far");
  cam.projection = perspective_d3d(yfov, aspect, cam.znear, cam.zfar, cam.reversed_z);
  return cam;
}

} // namespace dsr
