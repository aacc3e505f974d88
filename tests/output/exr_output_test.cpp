// EXR files written by dsr, read back with OpenEXR: exact channel set, types and values.
#include <array>
#include <limits>
#include <map>

#include <Imath/half.h>
#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfStandardAttributes.h>
#include <OpenEXR/ImfStringAttribute.h>

#include "dsr/output.hpp"
#include "dsr/render.hpp"
#include "test_util.hpp"

namespace dsr {
namespace {

constexpr int W = 40, H = 30;

// A quad at z = -5 facing the camera at the origin, covering the centre of the view only. Unlit
// unless `shading_layers`: then a dielectric lit by the default light, with the diffuse, specular
// and lights layers.
std::filesystem::path write_plane(LayerSet aovs, bool half, const std::string &name, bool shading_layers = false) {
  Scene scene = test::make_scene({{-1, -1, -5}, {1, -1, -5}, {-1, 1, -5}, {1, 1, -5}}, {0, 1, 2, 1, 3, 2});
  scene.materials[0].base_color_factor = glm::vec4(0.25f, 0.5f, 0.75f, 1.0f);
  scene.materials[0].roughness_factor = 0.3f;
  scene.materials[0].metallic_factor = 0.0f;
  scene.materials[0].unlit = !shading_layers; // unlit: the beauty is the base color, exactly
  RenderSettings s = test::settings(W, H);
  s.camera.eye = glm::vec3(0, 0, 0);
  s.camera.target = glm::vec3(0, 0, -1);
  s.camera.znear = 1.0f;
  s.camera.zfar = 10.0f;
  s.aovs = aovs;
  s.lighting.split_layers = shading_layers;
  s.lighting.lights_layer = shading_layers;
  RenderStats stats;
  const RenderOutput out = render(scene, s, stats);
  ExrOptions opt;
  opt.half_beauty = half;
  opt.layers = out.gbuffer.layers & aovs;
  opt.scene_file = "plane";
  opt.settings_json = "{}";
  const auto file = test::temp_dir("exr") / (name + ".exr");
  write_exr(file, out, opt);
  return file;
}

std::map<std::string, Imf::PixelType> channels_of(const Imf::InputFile &in) {
  std::map<std::string, Imf::PixelType> out;
  for (auto it = in.header().channels().begin(); it != in.header().channels().end(); ++it)
    out[it.name()] = it.channel().type;
  return out;
}

template <typename T> std::vector<T> read_channel(Imf::InputFile &in, const char *name, Imf::PixelType type) {
  std::vector<T> data(size_t(W) * H);
  Imf::FrameBuffer fb;
  fb.insert(name, Imf::Slice(type, reinterpret_cast<char *>(data.data()), sizeof(T), sizeof(T) * W));
  in.setFrameBuffer(fb);
  in.readPixels(0, H - 1);
  return data;
}

TEST(ExrOutput, ChannelsTypesAndValues) {
  const auto file = write_plane({Layer::Z, Layer::N, Layer::Roughness, Layer::Id}, false, "plane");
  Imf::InputFile in(file.c_str());
  const std::map<std::string, Imf::PixelType> expected = {
      {"R", Imf::FLOAT},         {"G", Imf::FLOAT},      {"B", Imf::FLOAT},      {"A", Imf::FLOAT},
      {"Z", Imf::FLOAT},         {"N.X", Imf::FLOAT},    {"N.Y", Imf::FLOAT},    {"N.Z", Imf::FLOAT},
      {"roughness", Imf::FLOAT}, {"id.prim", Imf::UINT}, {"id.inst", Imf::UINT}, {"id.mat", Imf::UINT}};
  EXPECT_EQ(channels_of(in), expected);
  ASSERT_TRUE(Imf::hasWorldToCamera(in.header()));
  EXPECT_EQ(in.header().typedAttribute<Imf::StringAttribute>("dsr:scene").value(), "plane");

  const auto z = read_channel<float>(in, "Z", Imf::FLOAT);
  const auto nz = read_channel<float>(in, "N.Z", Imf::FLOAT);
  const auto rough = read_channel<float>(in, "roughness", Imf::FLOAT);
  const auto inst = read_channel<uint32_t>(in, "id.inst", Imf::UINT);
  const auto prim = read_channel<uint32_t>(in, "id.prim", Imf::UINT);
  const auto mat = read_channel<uint32_t>(in, "id.mat", Imf::UINT);
  const auto red = read_channel<float>(in, "R", Imf::FLOAT);
  const auto alpha = read_channel<float>(in, "A", Imf::FLOAT);
  const size_t centre = size_t(H / 2 * W + W / 2), corner = 0;
  EXPECT_FLOAT_EQ(z[centre], 5.0f); // view depth of the plane
  EXPECT_FLOAT_EQ(nz[centre], 1.0f);
  EXPECT_FLOAT_EQ(rough[centre], 0.3f);
  EXPECT_EQ(inst[centre], 0u);
  EXPECT_EQ(mat[centre], 0u);
  EXPECT_LE(prim[centre], 1u);
  EXPECT_FLOAT_EQ(red[centre], 0.25f); // KHR_materials_unlit: the base color
  EXPECT_FLOAT_EQ(alpha[centre], 1.0f);
  EXPECT_EQ(z[corner], std::numeric_limits<float>::infinity());
  EXPECT_EQ(nz[corner], 0.0f); // a written layer holds its clear value at the sky
  EXPECT_EQ(rough[corner], 0.0f);
  EXPECT_EQ(inst[corner], 0xFFFFFFFFu);
  EXPECT_EQ(prim[corner], 0xFFFFFFFFu);
  EXPECT_FLOAT_EQ(alpha[corner], 0.0f);
}

TEST(ExrOutput, HalfBeautyAndOnlyRequestedLayers) {
  const auto file = write_plane({}, true, "half");
  Imf::InputFile in(file.c_str());
  const std::map<std::string, Imf::PixelType> expected = {
      {"R", Imf::HALF}, {"G", Imf::HALF}, {"B", Imf::HALF}, {"A", Imf::HALF}};
  EXPECT_EQ(channels_of(in), expected);
  // The values are the float beauty's, rounded to half: the unlit base colour where covered.
  const size_t centre = size_t(H / 2 * W + W / 2);
  const float expected_rgba[4] = {0.25f, 0.5f, 0.75f, 1.0f};
  const char *names[4] = {"R", "G", "B", "A"};
  for (int c = 0; c < 4; ++c) {
    Imf::InputFile again(file.c_str());
    const auto values = read_channel<Imath::half>(again, names[c], Imf::HALF);
    EXPECT_EQ(float(values[centre]), float(Imath::half(expected_rgba[c]))) << names[c];
    EXPECT_EQ(float(values[0]), 0.0f) << names[c];
  }
}

TEST(ExrOutput, ShadingLayersAddUpToTheBeauty) {
  const auto file = write_plane({}, false, "shading", true);
  Imf::InputFile in(file.c_str());
  const auto channels = channels_of(in);
  for (const char *name : {"diffuse.R", "diffuse.G", "diffuse.B", "specular.R", "specular.G", "specular.B"})
    EXPECT_EQ(channels.at(name), Imf::FLOAT) << name;
  EXPECT_EQ(channels.at("lights"), Imf::UINT);
  const auto alpha = read_channel<float>(in, "A", Imf::FLOAT);
  const auto lights = read_channel<uint32_t>(in, "lights", Imf::UINT);
  std::array<std::vector<float>, 3> beauty, diffuse, specular;
  for (int c = 0; c < 3; ++c) {
    beauty[size_t(c)] = read_channel<float>(in, std::string(1, "RGB"[c]).c_str(), Imf::FLOAT);
    diffuse[size_t(c)] = read_channel<float>(in, (std::string("diffuse.") + "RGB"[c]).c_str(), Imf::FLOAT);
    specular[size_t(c)] = read_channel<float>(in, (std::string("specular.") + "RGB"[c]).c_str(), Imf::FLOAT);
  }
  int lit = 0;
  for (size_t i = 0; i < size_t(W) * H; ++i) {
    if (alpha[i] == 0.0f) { // sky
      EXPECT_EQ(lights[i], 0u);
      EXPECT_EQ(beauty[0][i], 0.0f);
      continue;
    }
    ++lit;
    EXPECT_EQ(lights[i], 1u) << "the default light, at pixel " << i;
    for (int c = 0; c < 3; ++c)
      EXPECT_EQ(beauty[size_t(c)][i], diffuse[size_t(c)][i] + specular[size_t(c)][i]) << "pixel " << i;
    // The diffuse half follows the base color (0.25, 0.5, 0.75) under a white light; a dielectric's
    // specular half is the same in every channel.
    EXPECT_GT(diffuse[0][i], 0.0f);
    EXPECT_NEAR(diffuse[0][i] / diffuse[2][i], 1.0f / 3.0f, 1e-6f);
    EXPECT_NEAR(diffuse[1][i] / diffuse[2][i], 2.0f / 3.0f, 1e-6f);
    EXPECT_GT(specular[0][i], 0.0f);
    EXPECT_EQ(specular[0][i], specular[2][i]);
  }
  EXPECT_GT(lit, 0);
}

TEST(ExrOutput, NoTemporaryFileIsLeftBehind) {
  const auto file = write_plane({Layer::Z}, false, "atomic");
  for (const auto &e : std::filesystem::directory_iterator(file.parent_path()))
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << e.path();
}

} // namespace
} // namespace dsr
