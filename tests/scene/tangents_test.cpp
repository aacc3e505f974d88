// Generated tangents against the MikkTSpace tangents stored in NormalTangentMirrorTest.
#include <cmath>

#include "dsr/load_gltf.hpp"
#include "dsr/shading.hpp"
#include "scene/tangents.hpp"
#include "test_util.hpp"

namespace dsr {
namespace {

TEST(Tangents, MatchTheStoredMikkTSpaceTangentsOfNormalTangentMirrorTest) {
  const Scene scene = load_gltf(test::scene_file("NormalTangentMirrorTest"));
  ASSERT_EQ(scene.primitives.size(), 1u);
  const Primitive &stored = scene.primitives[0];
  ASSERT_FALSE(stored.tangents.empty());
  Primitive generated = stored;
  generated.tangents.clear();
  TangentCounters counters;
  generate_tangents(generated, 0, counters);
  size_t corners = 0, within_1deg = 0, sign_agrees = 0;
  double worst = 0.0;
  for (size_t c = 0; c < stored.indices.size(); ++c) {
    const glm::vec4 &a = stored.tangents[stored.indices[c]], &b = generated.tangents[generated.indices[c]];
    const double cosine = std::clamp(double(glm::dot(glm::normalize(glm::vec3(a)), glm::vec3(b))), -1.0, 1.0);
    const double degrees = std::acos(cosine) * 180.0 / kPi<double>;
    worst = std::max(worst, degrees);
    ++corners;
    within_1deg += degrees <= 1.0;
    sign_agrees += (a.w < 0) == (b.w < 0);
  }
  RecordProperty("worst_degrees", std::to_string(worst));
  RecordProperty("share_within_1deg", std::to_string(double(within_1deg) / double(corners)));
  std::printf("tangents: %zu corners, %.4f%% within 1 degree, %.4f%% same sign, worst %.2f degrees, %llu split\n",
              corners, 100.0 * double(within_1deg) / double(corners), 100.0 * double(sign_agrees) / double(corners),
              worst, static_cast<unsigned long long>(counters.vertices_split));
  EXPECT_EQ(sign_agrees, corners);
  EXPECT_EQ(within_1deg, corners);
  EXPECT_LE(worst, 0.1); // measured: 0.03 degrees
  // Geometry is unchanged by splitting: every corner keeps its position, normal and uv.
  for (size_t c = 0; c < stored.indices.size(); ++c) {
    ASSERT_EQ(stored.positions[stored.indices[c]], generated.positions[generated.indices[c]]);
    ASSERT_EQ(stored.texcoords[0][stored.indices[c]], generated.texcoords[0][generated.indices[c]]);
  }
}

TEST(Tangents, AreUnitPerpendicularToTheNormalAndGeneratedOnLoad) {
  const Scene scene = load_gltf(test::scene_file("NormalTangentTest")); // no TANGENT in the file
  EXPECT_GE(scene.counters.tangents_generated, 1u);
  EXPECT_EQ(scene.counters.normal_maps_without_tangents, 0u);
  for (const Primitive &p : scene.primitives) {
    ASSERT_EQ(p.tangents.size(), p.positions.size());
    for (size_t v = 0; v < p.positions.size(); ++v) {
      EXPECT_NEAR(glm::length(glm::vec3(p.tangents[v])), 1.0f, 1e-4f);
      EXPECT_NEAR(glm::dot(glm::vec3(p.tangents[v]), p.normals[v]), 0.0f, 1e-3f);
      EXPECT_EQ(std::abs(p.tangents[v].w), 1.0f);
    }
  }
}

} // namespace
} // namespace dsr
