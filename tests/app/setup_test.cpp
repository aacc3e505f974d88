// --setup: a GPU harness's camera and lights in one file give the render the same command-line
// options would; a bad file is one line naming the file and the field.
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

#include <OpenImageIO/imageio.h>
#include <glm/gtc/matrix_transform.hpp>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "dsr/compare.hpp"
#include "test_util.hpp"

namespace dsr {
namespace {

namespace fs = std::filesystem;

const std::string kRoom = std::string(DSR_SOURCE_DIR) + "/scenes/default/room.gltf";

int run(const std::string &args, std::string *err = nullptr) {
  const fs::path file = test::temp_dir("setup") / "stderr.txt";
  const int rc = std::system((std::string(DSR_CLI) + " " + args + " > /dev/null 2> " + file.string()).c_str());
  if (err) {
    std::ifstream in(file);
    std::stringstream text;
    text << in.rdbuf();
    *err = text.str();
  }
  return WEXITSTATUS(rc);
}

nlohmann::json room_setup() {
  return {{"width", 40},
          {"height", 30},
          {"camera",
           {{"position", {0.5, 1.6, 5.5}},
            {"target", {0, 1, -1}},
            {"up", {0, 1, 0}},
            {"yfov_deg", 50},
            {"near", 0.1},
            {"far", 40}}},
          {"lights", {{{"type", "point"}, {"position", {0, 2.5, 0}}, {"color", {1, 0.9, 0.8}}, {"intensity", 20}}}}};
}

fs::path write(const std::string &name, const nlohmann::json &j) {
  const fs::path file = test::temp_dir("setup") / name;
  std::ofstream(file) << j.dump(1);
  return file;
}

TEST(Setup, GivesTheRenderThatTheSameOptionsGive) {
  const fs::path dir = test::temp_dir("setup");
  const fs::path setup = write("room.json", room_setup());
  nlohmann::json lights = {{"lights", room_setup()["lights"]}};
  const fs::path lights_file = write("lights.json", lights);
  ASSERT_EQ(run("render " + kRoom + " --setup " + setup.string() + " --aov Z -o " + (dir / "a.exr").string()), 0);
  ASSERT_EQ(run("render " + kRoom +
                " --width 40 --height 30 --eye 0.5,1.6,5.5 --target 0,1,-1 --up 0,1,0 --fov 50 --near 0.1 --far 40 "
                "--lights " +
                lights_file.string() + " --lights-mode replace --aov Z -o " + (dir / "b.exr").string()),
            0);
  CompareOptions o;
  o.max_abs = 0.0;
  o.all_pixels = true;
  const CompareReport r = compare_images(dir / "a.exr", dir / "b.exr", o);
  EXPECT_TRUE(r.passed()) << r.summary();
  EXPECT_EQ(r.width, 40);
  // A size on the command line wins over the file's; validate takes the setup too.
  ASSERT_EQ(
      run("render " + kRoom + " --setup " + setup.string() + " --width 20 --height 10 -o " + (dir / "c.exr").string()),
      0);
  EXPECT_EQ(compare_images(dir / "c.exr", dir / "c.exr", {}).width, 20);
  EXPECT_EQ(run("validate " + kRoom + " --setup " + setup.string()), 0);
  std::string err;
  EXPECT_EQ(run("render " + kRoom + " --setup " + setup.string() + " --eye 1,1,1 --target 0,0,0 -o " +
                    (dir / "d.exr").string(),
                &err),
            2);
  EXPECT_NE(err.find("--setup"), std::string::npos) << err;
}

// A camera given as the view and projection matrices of a harness (column-major, OpenGL or
// Direct3D clip space) renders what the look-at camera of the same view does: the matrices go
// through JSON and a clip-space change in float, so a few edge pixels may round the other way.
TEST(Setup, CameraMatricesInEitherClipSpaceGiveTheLookAtRender) {
  const fs::path dir = test::temp_dir("setup");
  const nlohmann::json base = room_setup();
  ASSERT_EQ(run("render " + kRoom + " --setup " + write("lookat.json", base).string() + " --aov id -o " +
                (dir / "lookat.exr").string()),
            0);
  const glm::mat4 view = glm::lookAtRH(glm::vec3(0.5f, 1.6f, 5.5f), glm::vec3(0, 1, -1), glm::vec3(0, 1, 0));
  const float fov = glm::radians(50.0f), aspect = 40.0f / 30.0f;
  auto as_json = [](const glm::mat4 &m) {
    nlohmann::json a = nlohmann::json::array();
    for (int k = 0; k < 16; ++k)
      a.push_back(m[k / 4][k % 4]);
    return a;
  };
  for (const std::string clip : {"opengl", "direct3d"}) {
    SCOPED_TRACE(clip);
    nlohmann::json j = base;
    const glm::mat4 projection = clip == "opengl" ? glm::perspectiveRH_NO(fov, aspect, 0.1f, 40.0f)
                                                  : glm::perspectiveRH_ZO(fov, aspect, 0.1f, 40.0f);
    j["camera"] = {{"view", as_json(view)}, {"projection", as_json(projection)}, {"clip", clip}};
    const fs::path out = dir / (clip + ".exr");
    std::string err;
    ASSERT_EQ(
        run("render " + kRoom + " --setup " + write(clip + ".json", j).string() + " --aov id -o " + out.string(), &err),
        0)
        << err;
    CompareOptions o;
    o.all_pixels = true;
    o.channels = {"R", "G", "B", "id.inst", "id.prim"};
    o.max_rel = 1e-3;
    o.allow_pixels = 1.0;
    o.allow_pixels_percent = true;
    const CompareReport r = compare_images(out, dir / "lookat.exr", o);
    EXPECT_TRUE(r.passed()) << r.summary();
    // The projection the render used (header dsr:projection) is the look-at camera's Direct3D
    // one: a matrix read in the wrong clip space would move its near plane, not its pixels here.
    const auto projection_of = [](const fs::path &exr) {
      auto in = OIIO::ImageInput::open(exr.string());
      const OIIO::ParamValue *p = in ? in->spec().find_attribute("dsr:projection") : nullptr;
      std::vector<float> m(16, NAN);
      if (p && p->type() == OIIO::TypeMatrix44) std::memcpy(m.data(), p->data(), 16 * sizeof(float));
      return m;
    };
    const std::vector<float> got = projection_of(out), expected = projection_of(dir / "lookat.exr");
    for (int k = 0; k < 16; ++k)
      EXPECT_NEAR(got[size_t(k)], expected[size_t(k)], 1e-5f * (1.0f + std::abs(expected[size_t(k)]))) << k;
  }
  // A projection that is neither perspective nor orthographic, a missing clip space.
  nlohmann::json j = base;
  j["camera"] = {{"view", as_json(view)}, {"projection", as_json(glm::mat4(2.0f))}, {"clip", "direct3d"}};
  std::string err;
  EXPECT_EQ(
      run("render " + kRoom + " --setup " + write("skew.json", j).string() + " -o " + (dir / "s.exr").string(), &err),
      2);
  EXPECT_NE(err.find("skew.json: camera"), std::string::npos) << err;
  j["camera"] = {{"view", as_json(view)}, {"projection", as_json(glm::perspectiveRH_ZO(fov, aspect, 0.1f, 4.0f))}};
  EXPECT_EQ(
      run("render " + kRoom + " --setup " + write("noclip.json", j).string() + " -o " + (dir / "s.exr").string(), &err),
      2);
  EXPECT_NE(err.find("'clip'"), std::string::npos) << err;
}

TEST(Setup, ABadFileNamesTheFileAndTheField) {
  const fs::path dir = test::temp_dir("setup");
  auto refused = [&](const std::string &name, nlohmann::json j, const std::string &expected) {
    SCOPED_TRACE(name);
    const fs::path file = write(name + ".json", j);
    std::string err;
    EXPECT_EQ(run("render " + kRoom + " --setup " + file.string() + " -o " + (dir / "x.exr").string(), &err), 2);
    EXPECT_NE(err.find(file.string()), std::string::npos) << err;
    EXPECT_NE(err.find(expected), std::string::npos) << err;
    EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
    EXPECT_FALSE(fs::exists(dir / "x.exr"));
  };
  nlohmann::json j = room_setup();
  j["camera"].erase("yfov_deg");
  refused("no_fov", j, "'yfov_deg' is missing");
  j = room_setup();
  j["camera"].erase("target");
  refused("no_target", j, "'target' is missing");
  j = room_setup();
  j["camera"]["position"] = {1e39, 0, 0}; // overflows a float
  refused("infinite", j, "'position' must be finite");
  j = room_setup();
  j["lights"][0]["intensity"] = -1;
  refused("negative", j, "'intensity' must not be negative");
  j = room_setup();
  j["lights"][0]["color"] = {1, -0.5, 1};
  refused("negative_color", j, "'color' must not be negative");
  j = room_setup();
  j.erase("lights");
  refused("no_lights", j, "expected {\"lights\"");
  // Not JSON at all (JSON has no NaN).
  const fs::path nan_file = dir / "nan.json";
  std::ofstream(nan_file) << "{\"camera\": {\"position\": [NaN, 0, 0]}}";
  std::string err;
  EXPECT_EQ(run("render " + kRoom + " --setup " + nan_file.string() + " -o " + (dir / "x.exr").string(), &err), 2);
  EXPECT_NE(err.find("nan.json: not valid JSON"), std::string::npos) << err;
}

// extensionsUsed that dsr does not implement are said once each on stderr, listed in the stats
// and in the EXR header; info lists them too.
TEST(IgnoredExtensions, AreSaidCountedAndRecorded) {
  const fs::path dir = test::temp_dir("setup");
  std::ifstream in(kRoom);
  nlohmann::json room = nlohmann::json::parse(in);
  room["extensionsUsed"] = {"KHR_materials_sheen", "EXT_mesh_gpu_instancing", "KHR_materials_sheen\x1b[2J"};
  for (const auto &b : room["buffers"]) // the room's buffers beside the copy
    fs::copy_file(fs::path(kRoom).parent_path() / b["uri"].get<std::string>(), dir / b["uri"].get<std::string>(),
                  fs::copy_options::overwrite_existing);
  const fs::path scene = write("extensions.gltf", room);
  std::string err;
  ASSERT_EQ(run("render " + scene.string() + " --camera view --width 16 --height 12 -o " + (dir / "e.exr").string() +
                    " --stats " + (dir / "e.json").string(),
                &err),
            0)
      << err;
  EXPECT_NE(err.find("ignores extension KHR_materials_sheen (in extensionsUsed"), std::string::npos) << err;
  EXPECT_NE(err.find("ignores extension EXT_mesh_gpu_instancing"), std::string::npos) << err;
  EXPECT_NE(err.find("KHR_materials_sheen\\x1b[2J"), std::string::npos) << err; // escaped, not sent raw
  EXPECT_EQ(err.find('\x1b'), std::string::npos);
  std::ifstream stats_in(dir / "e.json");
  const nlohmann::json stats = nlohmann::json::parse(stats_in);
  EXPECT_EQ(stats["counters"]["extensions_ignored"], 3);
  EXPECT_NE(stats["run"]["ignored_extensions"].get<std::string>().find("EXT_mesh_gpu_instancing"), std::string::npos);
  std::ifstream exr(dir / "e.exr", std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(exr)), {});
  EXPECT_NE(bytes.find("dsr:ignoredExtensions"), std::string::npos);
  EXPECT_NE(bytes.find("KHR_materials_sheen,EXT_mesh_gpu_instancing"), std::string::npos);
}

} // namespace
} // namespace dsr
