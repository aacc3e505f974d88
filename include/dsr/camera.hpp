// The render camera: Direct3D clip space (z in [0, w]), NDC +y up, image row 0 at the top (docs/design.md §2).
#pragma once

#include <optional>
#include <string>

#include <glm/glm.hpp>

#include "dsr/scene.hpp"
#include "dsr/settings.hpp"

namespace dsr {

struct Camera {
  glm::mat4 world_to_camera{1.0f};
  glm::mat4 projection{1.0f}; // camera -> clip
  ProjectionType type = ProjectionType::Perspective;
  float znear = 0.1f;
  float zfar = 1000.0f; // infinity: infinite perspective projection
  bool reversed_z = false;
  std::string source;       // for people: "glTF camera 'name'", "command line" or "auto-framed"
  bool auto_framed = false; // no camera was given: framed from the scene's bounds

  glm::mat4 world_to_clip() const { return projection * world_to_camera; }
  glm::vec3 eye() const;
  // The view depth (distance along the view direction, > 0 in front) of a depth-buffer value.
  float view_depth(float window_depth) const;
};

// An OpenGL projection (clip z in [-w, w]) as the Direct3D one (z in [0, w]) of the same camera:
// z' = (z + w) / 2.
glm::mat4 opengl_to_d3d_clip(const glm::mat4 &opengl_projection);

// The camera of a view and a Direct3D-clip projection matrix; throws dsr::Error when the
// projection is neither perspective (w = -z) nor orthographic, or its near and far are not
// 0 < near < far.
Camera camera_from_matrices(const glm::mat4 &view, const glm::mat4 &projection);

// Direction from which an auto-framed camera looks at the scene's bounding sphere:
// 30 degrees to the right of +Z and 20 degrees above the horizon.
glm::vec3 auto_frame_direction();

glm::mat4 perspective_d3d(float yfov, float aspect, float znear, float zfar, bool reversed_z);
glm::mat4 orthographic_d3d(float xmag, float ymag, float znear, float zfar, bool reversed_z);

// Picks a glTF camera, the eye/target camera, or frames the scene's bounds (in that order).
Camera make_camera(const Scene &scene, const CameraRequest &request, int width, int height);

} // namespace dsr
