// dsr against real GPU renderers (tests/data/gpu-images): with dsr set up like the renderer,
// `dsr compare` passes at a tolerance derived from what the two legitimately differ in; with one
// setting wrong it fails. The counts in the comments were measured on this code (640x360).
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "dsr/compare.hpp"
#include "test_util.hpp"

namespace dsr {
namespace {

const std::filesystem::path kFixtures = std::filesystem::path(DSR_SOURCE_DIR) / "tests/data/gpu-images";

// Renders `scene` with its fixture setup (or `setup`) and `options`; returns the EXR.
std::filesystem::path render(const std::string &scene, const std::string &tag, const std::string &options,
                             std::filesystem::path setup = {}) {
  if (setup.empty()) setup = kFixtures / scene / "setup.json";
  const auto out = test::temp_dir("gpu_fixtures") / (scene + "_" + tag + ".exr");
  const std::string cmd = std::string(DSR_CLI) + " render " + test::scene_file(scene).string() + " --setup " +
                          setup.string() + " --shadows none --aov id,Z " + options + " -o " + out.string() +
                          " 2> /dev/null";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  return out;
}

// The fixture's setup with every light 10 % brighter.
std::filesystem::path brighter_setup(const std::string &scene) {
  std::ifstream in(kFixtures / scene / "setup.json");
  nlohmann::json j = nlohmann::json::parse(in);
  for (auto &light : j["lights"])
    light["intensity"] = light["intensity"].get<double>() * 1.1;
  const auto file = test::temp_dir("gpu_fixtures") / (scene + "_brighter.json");
  std::ofstream(file) << j.dump();
  return file;
}

// The Khronos viewer's 8-bit canvas: gamma 2.2 codes, each TEST pixel against REF's 3x3
// neighbourhood (OpenGL's fill rule and pixel centres move edges and sub-pixel highlights by a
// pixel), at most `codes` off on all but `allowed_percent` of the covered pixels.
CompareReport against_khronos(const std::string &scene, const std::filesystem::path &ref, double codes,
                              double allowed_percent) {
  CompareOptions o;
  o.display = DisplayEncoding::Gamma22;
  o.max_codes = codes;
  o.shift_tolerance = 1;
  o.allow_pixels = allowed_percent;
  o.allow_pixels_percent = true;
  return compare_images(kFixtures / scene / "khronos.png", ref, o);
}

// The llvmpipe renderer's linear float RGB, same shift tolerance: radiance within 0.002 (about
// half an 8-bit code at mid grey) on all but 0.1 % of the covered pixels.
CompareReport against_llvmpipe(const std::string &scene, const std::filesystem::path &ref) {
  CompareOptions o;
  o.channels = {"R", "G", "B"};
  o.max_abs = 0.002;
  o.shift_tolerance = 1;
  o.allow_pixels = 0.1;
  o.allow_pixels_percent = true;
  return compare_images(kFixtures / scene / "llvmpipe.exr", ref, o);
}

// The viewer samples textures trilinearly with 16x anisotropy: dsr set up like it.
const std::string kAsKhronos = "--anisotropy 16";

// Untextured: nothing but the BRDF and the fill rule differ. Measured: 10 of 88,721 covered
// pixels more than one code off (0.011 %); simplified mix 44,114; lights 10 % brighter 20,336.
TEST(GpuFixtures, KhronosViewerMetalRoughSpheres) {
  const std::string scene = "MetalRoughSpheresNoTextures";
  const CompareReport right = against_khronos(scene, render(scene, "spec", kAsKhronos), 1, 0.1);
  EXPECT_TRUE(right.passed()) << right.summary();
  EXPECT_GT(right.pixels_compared, 80000u);
  EXPECT_FALSE(against_khronos(scene, render(scene, "simplified", kAsKhronos + " --brdf simplified"), 1, 0.1).passed());
  EXPECT_FALSE(against_khronos(scene, render(scene, "bright", kAsKhronos, brighter_setup(scene)), 1, 0.1).passed());
}

// A texture seen at an angle. Measured: 20 of 166,790 pixels over one code (0.012 %); without
// anisotropic filtering 520; lights 10 % brighter 159,435.
TEST(GpuFixtures, KhronosViewerBoxTextured) {
  const std::string scene = "BoxTextured";
  const CompareReport right = against_khronos(scene, render(scene, "spec", kAsKhronos), 1, 0.1);
  EXPECT_TRUE(right.passed()) << right.summary();
  EXPECT_FALSE(against_khronos(scene, render(scene, "isotropic", ""), 1, 0.1).passed());
  EXPECT_FALSE(against_khronos(scene, render(scene, "bright", kAsKhronos, brighter_setup(scene)), 1, 0.1).passed());
}

// Every material map, minified: mip chains and LOD rounding differ a little between the viewer's
// GPU and dsr, so the tolerance is 2 codes on all but 0.4 % of the covered pixels. Measured:
// 216 of 86,018 pixels over 2 codes (0.25 %); with Filament's 0.045 roughness floor 549
// (0.64 %, the visor); without anisotropic filtering 2,186.
TEST(GpuFixtures, KhronosViewerDamagedHelmet) {
  const std::string scene = "DamagedHelmet";
  const CompareReport right = against_khronos(scene, render(scene, "spec", kAsKhronos), 2, 0.4);
  EXPECT_TRUE(right.passed()) << right.summary();
  const CompareReport floored =
      against_khronos(scene, render(scene, "floor", kAsKhronos + " --min-roughness 0.045"), 2, 0.4);
  EXPECT_FALSE(floored.passed()) << floored.summary();
  EXPECT_FALSE(against_khronos(scene, render(scene, "isotropic", ""), 2, 0.4).passed());
}

// The deferred llvmpipe renderer: simplified mix, no normal, occlusion or emissive maps. Measured
// over 0.002: MetalRoughSpheres 4 of 88,721 (spec mix: 40,064); DamagedHelmet 75 of 86,018 (spec
// mix 5,910; with its maps 10,470); BoxTextured 81 of 166,790.
TEST(GpuFixtures, LlvmpipeDeferredRendererInLinearFloat) {
  const std::string as_llvmpipe = "--brdf simplified --no-normal-maps --no-occlusion-maps --no-emission "
                                  "--blend-as-opaque";
  for (const std::string scene : {"MetalRoughSpheresNoTextures", "DamagedHelmet", "BoxTextured"}) {
    SCOPED_TRACE(scene);
    const CompareReport right = against_llvmpipe(scene, render(scene, "llvmpipe", as_llvmpipe));
    EXPECT_TRUE(right.passed()) << right.summary();
  }
  EXPECT_FALSE(against_llvmpipe("MetalRoughSpheresNoTextures",
                                render("MetalRoughSpheresNoTextures", "spec_mix",
                                       "--no-normal-maps --no-occlusion-maps --no-emission --blend-as-opaque"))
                   .passed());
  EXPECT_FALSE(against_llvmpipe("DamagedHelmet", render("DamagedHelmet", "with_maps", "--brdf simplified")).passed());
}

} // namespace
} // namespace dsr
