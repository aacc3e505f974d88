// Homogeneous clipping of one triangle against the depth range and the guard band (docs/design.md §3).
#pragma once

#include <array>
#include <cstdint>

#include <glm/glm.hpp>

namespace dsr {

// Outcode bits of a clip-space vertex.
enum ClipBits : uint16_t {
  kBelowNear = 1 << 0,  // z < 0
  kBeyondFar = 1 << 1,  // z > w
  kLeft = 1 << 2,       // x < -w
  kRight = 1 << 3,      // x > w
  kBottom = 1 << 4,     // y < -w
  kTop = 1 << 5,        // y > w
  kGuardLeft = 1 << 6,  // x < -gx w
  kGuardRight = 1 << 7, // x > gx w
  kGuardBottom = 1 << 8,
  kGuardTop = 1 << 9,
  kNonFinite = 1 << 10,
  kViewportBits = kBelowNear | kBeyondFar | kLeft | kRight | kBottom | kTop,
  kMustClipBits = kBelowNear | kBeyondFar | kGuardLeft | kGuardRight | kGuardBottom | kGuardTop,
};

// The guard band in NDC units: |x_ndc| <= gx, |y_ndc| <= gy keeps window coordinates within
// +-2^18 pixels of the viewport centre, so that 24.8 fixed-point edge functions fit in int64.
struct GuardBand {
  float gx = 1.0f, gy = 1.0f;
  static GuardBand for_viewport(int width, int height);
};

uint16_t outcode(const glm::vec4 &clip, const GuardBand &guard);

// A vertex of a clipped polygon: its clip-space position and its barycentric coordinates in
// the original triangle (so that attributes are interpolated from the original vertices).
struct ClipVertex {
  glm::vec4 clip;
  glm::vec3 bary;
};

struct ClipPolygon {
  // Clipping a triangle by 6 planes adds at most one vertex per plane.
  std::array<ClipVertex, 9> v;
  int count = 0;
};

// Clips triangle (a, b, c) against every plane named in `planes` (kMustClipBits subset).
ClipPolygon clip_triangle(const glm::vec4 &a, const glm::vec4 &b, const glm::vec4 &c, uint16_t planes,
                          const GuardBand &guard);

} // namespace dsr
