// Loading: every test scene loads with counts equal to an independent count from its JSON;
// primitive modes, sparse and normalized accessors, instancing, negative scale, cameras, lights.
#include <fstream>
#include <functional>

#include <nlohmann/json.hpp>

#include "dsr/error.hpp"
#include "dsr/load_gltf.hpp"
#include "scene/gltf_fixture.hpp"
#include "test_util.hpp"

namespace dsr {
namespace {

// Counts straight from the JSON, as scenes/README.md counts them: every node reached
// from the default scene's roots, each (node, triangle primitive) pair once.
struct JsonCounts {
  uint64_t triangles = 0, instances = 0, cameras = 0, lights = 0, points_and_lines = 0;
};

JsonCounts count_from_json(const std::filesystem::path &file) {
  const nlohmann::json j = nlohmann::json::parse(std::ifstream(file));
  JsonCounts c;
  const int scene = j.value("scene", 0);
  std::function<void(int)> visit = [&](int n) {
    const auto &node = j["nodes"][size_t(n)];
    if (node.contains("mesh"))
      for (const auto &p : j["meshes"][node["mesh"].get<size_t>()]["primitives"]) {
        const int mode = p.value("mode", 4);
        if (mode < 4) {
          ++c.points_and_lines;
          continue;
        }
        const uint64_t count = p.contains("indices")
                                   ? j["accessors"][p["indices"].get<size_t>()]["count"].get<uint64_t>()
                                   : j["accessors"][p["attributes"]["POSITION"].get<size_t>()]["count"].get<uint64_t>();
        c.triangles += mode == 4 ? count / 3 : (count >= 3 ? count - 2 : 0);
        ++c.instances;
      }
    if (node.contains("camera")) ++c.cameras;
    if (node.contains("extensions") && node["extensions"].contains("KHR_lights_punctual")) ++c.lights;
    for (const auto &child : node.value("children", nlohmann::json::array()))
      visit(child.get<int>());
  };
  if (j.contains("scenes"))
    for (const auto &root : j["scenes"][size_t(scene)]["nodes"])
      visit(root.get<int>());
  return c;
}

TEST(LoadGltf, EveryTestSceneLoadsWithIndependentCounts) {
  int scenes = 0;
  for (const auto &file : test::all_scene_files()) {
    if (file.extension() != ".gltf") continue;
    SCOPED_TRACE(file.string());
    const JsonCounts expected = count_from_json(file);
    const Scene scene = load_gltf(file);
    EXPECT_EQ(scene.triangle_count(), expected.triangles);
    EXPECT_EQ(scene.instances.size(), expected.instances);
    EXPECT_EQ(scene.cameras.size(), expected.cameras);
    EXPECT_EQ(scene.lights.size(), expected.lights);
    EXPECT_EQ(scene.counters.point_primitives_skipped + scene.counters.line_primitives_skipped,
              expected.points_and_lines);
    EXPECT_FALSE(scene.bounds.empty());
    ++scenes;
  }
  EXPECT_GE(scenes, 30); // scenes/README.md
}

TEST(LoadGltf, KnownSceneFacts) {
  const Scene spheres = load_gltf(test::scene_file("MetalRoughSpheresNoTextures"));
  EXPECT_EQ(spheres.triangle_count(), 1040409u); // scenes/README.md
  const Scene igea = load_gltf(test::scene_file("Igea"));
  EXPECT_EQ(igea.triangle_count(), 268686u);
  // MultipleScenes: its default scene is 1; --scene 0 picks the other one.
  LoadOptions scene0, scene7;
  scene0.scene = 0;
  scene7.scene = 7;
  const Scene s0 = load_gltf(test::scene_file("MultipleScenes"), scene0);
  const Scene s1 = load_gltf(test::scene_file("MultipleScenes"));
  EXPECT_EQ(s1.scene_index, 1);
  ASSERT_EQ(s0.instances.size(), 1u);
  ASSERT_EQ(s1.instances.size(), 1u);
  EXPECT_EQ(s0.instances[0].node, 0); // each scene places its own node's mesh
  EXPECT_EQ(s1.instances[0].node, 1);
  EXPECT_THROW(load_gltf(test::scene_file("MultipleScenes"), scene7), Error);
  // Textures decode through OpenImageIO into mip chains down to 1x1.
  const Scene box = load_gltf(test::scene_file("BoxTextured"));
  ASSERT_EQ(box.mip_chains.size(), 1u);
  EXPECT_EQ(box.mip_chains[0].levels.back().width, 1);
  EXPECT_TRUE(box.mip_chains[0].srgb);
  // KHR_materials_emissive_strength multiplies the emissive factor.
  const Scene emissive = load_gltf(test::scene_file("EmissiveStrengthTest"));
  float max_emission = 0.0f;
  for (const Material &m : emissive.materials)
    max_emission = std::max(max_emission, m.emissive_factor.r);
  EXPECT_GT(max_emission, 1.0f);
  const Scene unlit = load_gltf(test::scene_file("UnlitTest"));
  EXPECT_TRUE(unlit.materials[0].unlit);
}

TEST(LoadGltf, StripsAndFansFollowTheSpecificationOrder) {
  auto f = test::GltfFixture::triangle();
  const float positions[15] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0, 2, 1, 0};
  f.bin.clear();
  const size_t off = f.append(positions, sizeof positions);
  f.json["bufferViews"] = {{{"buffer", 0}, {"byteOffset", off}, {"byteLength", sizeof positions}}};
  f.json["accessors"] = {{{"bufferView", 0}, {"componentType", 5126}, {"count", 5}, {"type", "VEC3"}}};
  f.json["buffers"][0]["byteLength"] = f.bin.size();
  f.json["meshes"][0]["primitives"] = {{{"attributes", {{"POSITION", 0}}}, {"mode", 5}},
                                       {{"attributes", {{"POSITION", 0}}}, {"mode", 6}}};
  const Scene s = load_gltf(f.write_gltf(test::temp_dir("modes"), "modes"));
  ASSERT_EQ(s.primitives.size(), 2u);
  EXPECT_EQ(s.primitives[0].indices, (std::vector<uint32_t>{0, 1, 2, 1, 3, 2, 2, 3, 4}));
  EXPECT_EQ(s.primitives[1].indices, (std::vector<uint32_t>{1, 2, 0, 2, 3, 0, 3, 4, 0}));
  EXPECT_TRUE(s.primitives[0].normals.empty()); // flat normals from the geometric normal
}

TEST(LoadGltf, SparseAndNormalizedAccessors) {
  auto f = test::GltfFixture::triangle();
  // NORMAL as normalized signed bytes (KHR_mesh_quantization style), and a sparse override of
  // POSITION vertex 2.
  const int8_t normals[12] = {0, 0, 127, 0, -128, 0, 0, 0, 0, 127, 0, 0};
  const uint16_t sparse_index[1] = {2};
  const float sparse_value[3] = {0, 5, 0};
  const size_t n_off = f.append(normals, sizeof normals);
  const size_t i_off = f.append(sparse_index, sizeof sparse_index);
  const size_t v_off = f.append(sparse_value, sizeof sparse_value);
  f.json["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", n_off}, {"byteLength", 12}, {"byteStride", 4}});
  f.json["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", i_off}, {"byteLength", 2}});
  f.json["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", v_off}, {"byteLength", 12}});
  f.json["accessors"][1] = {
      {"bufferView", 3}, {"componentType", 5120}, {"normalized", true}, {"count", 3}, {"type", "VEC3"}};
  f.json["accessors"][0]["sparse"] = {
      {"count", 1}, {"indices", {{"bufferView", 4}, {"componentType", 5123}}}, {"values", {{"bufferView", 5}}}};
  f.json["buffers"][0]["byteLength"] = f.bin.size();
  const Scene s = load_gltf(f.write_gltf(test::temp_dir("sparse"), "sparse"));
  const Primitive &p = s.primitives[0];
  EXPECT_EQ(p.positions[2], glm::vec3(0, 5, 0));
  EXPECT_EQ(p.positions[1], glm::vec3(1, 0, 0));
  EXPECT_FLOAT_EQ(p.normals[0].z, 1.0f);
  EXPECT_FLOAT_EQ(p.normals[1].x, -1.0f); // -128 clamps to -1 (glTF 2.0 §3.11)
}

TEST(LoadGltf, InstancesMatricesAndNegativeScale) {
  auto f = test::GltfFixture::triangle();
  f.json["nodes"] = {{{"children", {1, 2}}, {"translation", {10, 0, 0}}},
                     {{"mesh", 0}, {"scale", {-1, 1, 1}}},
                     {{"mesh", 0}, {"matrix", {2, 0, 0, 0, 0, 2, 0, 0, 0, 0, 2, 0, 0, 3, 0, 1}}}};
  const Scene s = load_gltf(f.write_gltf(test::temp_dir("inst"), "inst"));
  ASSERT_EQ(s.instances.size(), 2u);
  EXPECT_EQ(s.primitives.size(), 1u); // the mesh is shared, not copied
  EXPECT_TRUE(s.instances[0].flips_winding);
  EXPECT_FALSE(s.instances[1].flips_winding);
  EXPECT_EQ(glm::vec3(s.instances[1].world * glm::vec4(1, 0, 0, 1)), glm::vec3(12, 3, 0));
  EXPECT_EQ(glm::vec3(s.instances[0].world * glm::vec4(1, 0, 0, 1)), glm::vec3(9, 0, 0));
}

} // namespace
} // namespace dsr
