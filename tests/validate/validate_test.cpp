// dsr validate: the rasterizer agrees with Embree ray casting on every test scene, and the
// comparison does catch a rasterizer that is off.
#include <filesystem>

#include <glm/gtc/matrix_transform.hpp>

#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include "dsr/load_gltf.hpp"
#include "dsr/validate.hpp"
#include "test_util.hpp"

namespace dsr {
namespace {

TEST(Validate, EveryTestSceneHasNoInteriorDisagreement) {
  int scenes = 0;
  for (const auto &file : test::all_scene_files()) {
    const Scene scene = load_gltf(file);
    RaySceneStats stats;
    const RayScene rays(scene, stats);
    const ValidationReport r = validate(scene, test::settings(160, 120), rays);
    EXPECT_EQ(r.interior, 0u) << file;
    EXPECT_EQ(r.depth_over_tolerance, 0u) << file;
    EXPECT_EQ(r.normal_over_tolerance, 0u) << file;
    EXPECT_EQ(r.agree + r.edge + r.interior, 160u * 120u) << file;
    ++scenes;
  }
  EXPECT_GE(scenes, 30); // scenes/README.md
}

TEST(Validate, OrthographicAndReversedZCamerasAgreeToo) {
  const Scene scene = load_gltf(test::scene_file("Cameras"));
  RaySceneStats stats;
  const RayScene rays(scene, stats);
  for (const char *camera : {"0", "1"}) // Cameras.gltf: a perspective and an orthographic camera
    for (bool reversed : {false, true}) {
      RenderSettings s = test::settings(160, 120);
      s.camera.gltf_camera = camera;
      s.camera.reversed_z = reversed;
      const ValidationReport r = validate(scene, s, rays);
      EXPECT_TRUE(r.passed()) << "camera " << camera << (reversed ? " reversed-Z" : "");
      EXPECT_GT(r.agree - r.both_sky, 1000u) << "camera " << camera;
    }
}

TEST(Validate, CatchesARasterizerThatIsOff) {
  // Ray cast copies of the scene with a bug each: its two triangles listed the other way round
  // (every pixel sees another triangle id), and the quad moved 1 cm towards the camera (the same
  // ids, the depth off). The comparison must see interior disagreements in the first and depth
  // errors beyond tolerance in the second, as it would for a rasterizer with such bugs.
  Scene scene = test::make_scene({{-1, -1, -5}, {1, -1, -5}, {-1, 1, -5}, {1, 1, -5}}, {0, 1, 2, 1, 3, 2});
  Scene swapped = scene, moved = scene;
  swapped.primitives[0].indices = {1, 3, 2, 0, 1, 2};
  moved.instances[0] =
      make_instance(glm::translate(glm::mat4(1.0f), glm::vec3(0.0f, 0.0f, 0.01f)), 0, -1, moved.primitives[0].bounds);
  RenderSettings s = test::settings(64, 48);
  s.camera.eye = glm::vec3(0.0f);
  s.camera.target = glm::vec3(0, 0, -1);
  RaySceneStats stats;
  const RayScene same_rays(scene, stats), swapped_rays(swapped, stats), moved_rays(moved, stats);
  const ValidationReport good = validate(scene, s, same_rays);
  EXPECT_TRUE(good.passed());
  // The same surface, the same material values: the two beauties agree to float rounding.
  EXPECT_LT(good.max_beauty_relative_error, 1e-4);
  const ValidationReport ids = validate(scene, s, swapped_rays);
  EXPECT_FALSE(ids.passed());
  EXPECT_GT(ids.interior, 100u);
  const ValidationReport depth = validate(scene, s, moved_rays);
  EXPECT_FALSE(depth.passed());
  EXPECT_EQ(depth.interior, 0u);
  EXPECT_GT(depth.depth_over_tolerance, 100u);
}

} // namespace
} // namespace dsr
