// Homogeneous clipping: the clipped polygon lies inside the planes and keeps exact barycentrics.
#include <gtest/gtest.h>

#include "geometry/clip.hpp"

namespace dsr {
namespace {

TEST(Clip, PolygonLiesInsideTheNearPlaneAndReconstructsFromBarycentrics) {
  const glm::vec4 a(-1, -1, -0.5f, 0.2f), b(1, -1, 0.5f, 1.0f), c(0, 1, 0.8f, 2.0f);
  const GuardBand guard{100.0f, 100.0f};
  const uint16_t planes = (outcode(a, guard) | outcode(b, guard) | outcode(c, guard)) & kMustClipBits;
  ASSERT_EQ(planes, kBelowNear);
  const ClipPolygon poly = clip_triangle(a, b, c, planes, guard);
  ASSERT_EQ(poly.count, 4); // one vertex cut off: a quadrilateral
  for (int i = 0; i < poly.count; ++i) {
    const ClipVertex &v = poly.v[size_t(i)];
    EXPECT_GE(v.clip.z, -1e-6f);
    EXPECT_NEAR(v.bary.x + v.bary.y + v.bary.z, 1.0f, 1e-6f);
    const glm::vec4 rebuilt = v.bary.x * a + v.bary.y * b + v.bary.z * c;
    for (int k = 0; k < 4; ++k)
      EXPECT_NEAR(rebuilt[k], v.clip[k], 1e-5f);
  }
}

TEST(Clip, TriangleEntirelyOutsideAPlaneVanishes) {
  const GuardBand guard{4.0f, 4.0f};
  const ClipPolygon poly = clip_triangle({0, 0, -1, 1}, {1, 0, -2, 1}, {0, 1, -1, 1}, kBelowNear, guard);
  EXPECT_EQ(poly.count, 0);
}

TEST(Clip, GuardBandClippingKeepsWindowCoordinatesInRange) {
  const GuardBand guard = GuardBand::for_viewport(1920, 1080);
  const glm::vec4 a(-1e9f, -1, 0.5f, 1), b(1e9f, -1, 0.5f, 1), c(0, 1e9f, 0.5f, 1);
  const uint16_t planes = (outcode(a, guard) | outcode(b, guard) | outcode(c, guard)) & kMustClipBits;
  const ClipPolygon poly = clip_triangle(a, b, c, planes, guard);
  ASSERT_GE(poly.count, 3);
  for (int i = 0; i < poly.count; ++i) {
    EXPECT_LE(std::abs(poly.v[size_t(i)].clip.x), guard.gx * 1.0001f);
    EXPECT_LE(std::abs(poly.v[size_t(i)].clip.y), guard.gy * 1.0001f);
  }
}

} // namespace
} // namespace dsr
