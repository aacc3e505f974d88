// Pinned images: every scene of the repository rendered small under several setting combinations,
// each image's pixels (beauty, view depth, ids, ao) reduced to a SHA-256 and compared with the hashes
// committed in tests/data/pinned_hashes.json. A change inside every other test's tolerance still
// changes a hash. tools/bless-hashes rewrites the file (DSR_BLESS_HASHES=FILE); a commit that
// changes hashes says why in its message.
//
// The hashes are dsr's promise of byte-identical output for any thread count and SIMD width: a
// machine with another vector width than the one that blessed them (AVX-512 against AVX2) checks
// the SIMD targets against each other whenever it runs this test.
#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <openssl/evp.h>

#include "dsr/load_gltf.hpp"
#include "dsr/render.hpp"
#include "test_util.hpp"

namespace dsr {
namespace {

constexpr int kWidth = 64, kHeight = 36;
const std::filesystem::path kHashes = std::filesystem::path(DSR_SOURCE_DIR) / "tests/data/pinned_hashes.json";

struct Configuration {
  const char *name;
  bool blend_only; // meaningful only where the scene has alpha-BLEND materials
  void (*apply)(RenderSettings &);
};

const Configuration kConfigurations[] = {
    {"default", false, [](RenderSettings &) {}},
    {"spp4-gaussian", false,
     [](RenderSettings &s) {
       s.spp = 4;
       s.filter = PixelFilter::Gaussian;
     }},
    {"reversed-z-oct16-depth-position", false,
     [](RenderSettings &s) {
       s.camera.reversed_z = true;
       s.gbuffer_format.normals = NormalEncoding::Octahedral16;
       s.gbuffer_format.position = PositionSource::FromDepth;
     }},
    {"unshadowed-simplified-double-anisotropic", false,
     [](RenderSettings &s) {
       s.lighting.shadows = ShadowMethod::None;
       s.lighting.mix = MaterialMix::Simplified;
       s.lighting.precision = ShadingPrecision::Double;
       s.lighting.min_roughness = kFilamentMinRoughness<float>;
       s.anisotropy = 16;
     }},
    {"k-layers-2-transmittance", true,
     [](RenderSettings &s) {
       s.transparency.mode = TransparencyMode::KLayers;
       s.transparency.k_layers = 2;
       s.transparency.shadows = TransparentShadows::Transmittance;
     }},
    {"sorted-by-object", true, [](RenderSettings &s) { s.transparency.mode = TransparencyMode::SortedByObject; }},
    {"ambient-ao-raytraced", false,
     [](RenderSettings &s) {
       s.lighting.ambient = glm::vec3(0.25f);
       s.lighting.ao.method = AoMethod::RayTraced;
       s.lighting.ao.samples = 4;
     }},
    {"ambient-gtao-unshadowed", false,
     [](RenderSettings &s) {
       s.lighting.shadows = ShadowMethod::None;
       s.lighting.ambient = glm::vec3(0.25f);
       s.lighting.ao.method = AoMethod::Gtao;
     }},
    {"ambient-hbao-unshadowed", false,
     [](RenderSettings &s) {
       s.lighting.shadows = ShadowMethod::None;
       s.lighting.ambient = glm::vec3(0.25f);
       s.lighting.ao.method = AoMethod::Hbao;
     }},
    {"ambient-hbao-2008-unshadowed", false,
     [](RenderSettings &s) {
       s.lighting.shadows = ShadowMethod::None;
       s.lighting.ambient = glm::vec3(0.25f);
       s.lighting.ao.method = AoMethod::Hbao2008;
     }},
    {"ambient-ssao-blurred-multibounce", false,
     [](RenderSettings &s) {
       s.lighting.shadows = ShadowMethod::None;
       s.lighting.ambient = glm::vec3(0.25f);
       s.lighting.ao.method = AoMethod::Ssao;
       s.lighting.ao.blur.method = AoBlur::Bilateral;
       s.lighting.ao.multibounce = true;
     }},
};

// SHA-256 (OpenSSL) of the beauty's four float planes, the view depth, the three id planes and
// the ao layer.
std::string pixel_hash(const RenderOutput &out) {
  EVP_MD_CTX *ctx = EVP_MD_CTX_new();
  EVP_DigestInit_ex(ctx, EVP_sha256(), nullptr);
  const auto add = [&](const auto &plane) { EVP_DigestUpdate(ctx, plane.data(), plane.size() * sizeof(plane[0])); };
  for (const auto &plane : out.beauty.rgba)
    add(plane);
  const float *z = out.gbuffer.plane(Layer::Z, 0);
  EVP_DigestUpdate(ctx, z, out.gbuffer.pixel_count() * sizeof(float));
  for (const auto &plane : out.gbuffer.id)
    add(plane);
  add(out.beauty.ao); // empty without ambient occlusion
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int size = 0;
  EVP_DigestFinal_ex(ctx, digest, &size);
  EVP_MD_CTX_free(ctx);
  std::ostringstream hex;
  for (unsigned int i = 0; i < size; ++i)
    hex << std::hex << std::setw(2) << std::setfill('0') << int(digest[i]);
  return hex.str();
}

// The repository's scenes only (not $DSR_SCENES), by their folder names.
std::map<std::string, std::filesystem::path> repository_scenes() {
  std::map<std::string, std::filesystem::path> scenes;
  for (const char *root : {"scenes/khronos", "scenes/scanned"})
    for (const auto &entry : std::filesystem::directory_iterator(std::filesystem::path(DSR_SOURCE_DIR) / root))
      if (auto file = test::scene_in(entry.path())) scenes[entry.path().filename().string()] = *file;
  return scenes;
}

TEST(PinnedImages, EveryRepositorySceneHashesAsCommitted) {
  std::map<std::string, std::string> hashes;
  for (const auto &[name, file] : repository_scenes()) {
    SCOPED_TRACE(name);
    const Scene scene = load_gltf(file);
    const bool has_blend = std::any_of(scene.materials.begin(), scene.materials.end(),
                                       [](const Material &m) { return m.alpha_mode == AlphaMode::Blend; });
    std::unique_ptr<RayScene> bvh;
    for (const Configuration &c : kConfigurations) {
      if (c.blend_only && !has_blend) continue;
      RenderSettings s = test::settings(kWidth, kHeight);
      s.aovs = {Layer::Z, Layer::Id};
      c.apply(s);
      RenderStats stats;
      hashes[name + "/" + c.name] = pixel_hash(render(scene, s, stats, {.bvh = &bvh}));
    }
  }
  ASSERT_GE(hashes.size(), 30u * 4u);
  if (const char *bless = std::getenv("DSR_BLESS_HASHES")) {
    std::ofstream(bless) << nlohmann::json(hashes).dump(1) << "\n";
    GTEST_SKIP() << "wrote " << hashes.size() << " hashes to " << bless;
  }
  std::ifstream in(kHashes);
  ASSERT_TRUE(in) << kHashes << " is missing: run tools/bless-hashes";
  const std::map<std::string, std::string> pinned = nlohmann::json::parse(in);
  int changed = 0;
  for (const auto &[key, hash] : hashes) {
    const auto it = pinned.find(key);
    if (it == pinned.end()) {
      ADD_FAILURE() << key << " has no pinned hash (a new scene or setting: run tools/bless-hashes)";
    } else if (it->second != hash) {
      ADD_FAILURE() << key << " changed: " << hash << ", pinned " << it->second;
      ++changed;
    }
  }
  for (const auto &[key, hash] : pinned)
    EXPECT_TRUE(hashes.count(key)) << key << " is pinned but no longer rendered";
  RecordProperty("changed", changed);
}

// The hash sees a one-ulp change of one value.
TEST(PinnedImages, TheHashSeesOneUlp) {
  RenderSettings s = test::settings(2, 1);
  const Scene scene = test::make_scene({{-1, -1, -5}, {1, -1, -5}, {0, 1, -5}}, {0, 1, 2});
  s.camera.eye = glm::vec3(0, 0, 0);
  s.camera.target = glm::vec3(0, 0, -1);
  RenderStats stats;
  RenderOutput a = render(scene, s, stats);
  const std::string before = pixel_hash(a);
  a.beauty.rgba[1][0] = std::nextafter(a.beauty.rgba[1][0], 1.0f);
  EXPECT_NE(pixel_hash(a), before);
}

} // namespace
} // namespace dsr
