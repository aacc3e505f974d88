#include "geometry/clip.hpp"

#include <cmath>

namespace dsr {

GuardBand GuardBand::for_viewport(int width, int height) {
  constexpr float kGuardPixels = float(1 << 18);
  return {2.0f * kGuardPixels / float(width), 2.0f * kGuardPixels / float(height)};
}

uint16_t outcode(const glm::vec4 &c, const GuardBand &g) {
  if (!(std::isfinite(c.x) && std::isfinite(c.y) && std::isfinite(c.z) && std::isfinite(c.w))) return kNonFinite;
  uint16_t code = 0;
  if (c.z < 0.0f) code |= kBelowNear;
  if (c.z > c.w) code |= kBeyondFar;
  if (c.x < -c.w) code |= kLeft;
  if (c.x > c.w) code |= kRight;
  if (c.y < -c.w) code |= kBottom;
  if (c.y > c.w) code |= kTop;
  if (c.x < -g.gx * c.w) code |= kGuardLeft;
  if (c.x > g.gx * c.w) code |= kGuardRight;
  if (c.y < -g.gy * c.w) code |= kGuardBottom;
  if (c.y > g.gy * c.w) code |= kGuardTop;
  return code;
}

namespace {

// Signed distance to a clip plane; inside where >= 0.
float plane_distance(const glm::vec4 &c, uint16_t plane, const GuardBand &g) {
  switch (plane) {
  case kBelowNear: return c.z;
  case kBeyondFar: return c.w - c.z;
  case kGuardLeft: return c.x + g.gx * c.w;
  case kGuardRight: return g.gx * c.w - c.x;
  case kGuardBottom: return c.y + g.gy * c.w;
  default: return g.gy * c.w - c.y; // kGuardTop
  }
}

} // namespace

ClipPolygon clip_triangle(const glm::vec4 &a, const glm::vec4 &b, const glm::vec4 &c, uint16_t planes,
                          const GuardBand &guard) {
  ClipPolygon poly;
  poly.v[0] = {a, {1, 0, 0}};
  poly.v[1] = {b, {0, 1, 0}};
  poly.v[2] = {c, {0, 0, 1}};
  poly.count = 3;
  for (uint16_t plane : {kBelowNear, kBeyondFar, kGuardLeft, kGuardRight, kGuardBottom, kGuardTop}) {
    if (!(planes & plane)) continue;
    ClipPolygon out;
    for (int i = 0; i < poly.count; ++i) {
      const ClipVertex &p = poly.v[size_t(i)];
      const ClipVertex &q = poly.v[size_t((i + 1) % poly.count)];
      const float dp = plane_distance(p.clip, plane, guard), dq = plane_distance(q.clip, plane, guard);
      if (dp >= 0.0f) out.v[size_t(out.count++)] = p;
      if ((dp >= 0.0f) != (dq >= 0.0f)) {
        // Interpolate from the inside vertex so that the result is the same for both triangles
        // that share this edge.
        const bool p_inside = dp >= 0.0f;
        const ClipVertex &in = p_inside ? p : q;
        const ClipVertex &outside = p_inside ? q : p;
        const float din = p_inside ? dp : dq, dout = p_inside ? dq : dp;
        const float t = din / (din - dout);
        out.v[size_t(out.count++)] = {in.clip + t * (outside.clip - in.clip), in.bary + t * (outside.bary - in.bary)};
      }
    }
    poly = out;
    if (poly.count < 3) {
      poly.count = 0;
      break;
    }
  }
  return poly;
}

} // namespace dsr
