// Whole renders of real scenes: determinism across thread counts, every test scene renders,
// and the command line (exit codes, outputs) as a user runs it.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <iterator>

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <nlohmann/json.hpp>

#include "dsr/error.hpp"
#include "dsr/load_gltf.hpp"
#include "dsr/render.hpp"
#include "test_util.hpp"

namespace dsr {
namespace {

RenderOutput render_with_threads(const Scene &scene, int threads, int w, int h) {
  RenderSettings s = test::settings(w, h, 32);
  s.threads = threads;
  s.aovs = LayerSet::all();
  RenderStats stats;
  return render(scene, s, stats);
}

void expect_identical(const GBuffer &a, const GBuffer &b) {
  ASSERT_EQ(a.layers, b.layers);
  EXPECT_EQ(a.depth, b.depth);
  for (size_t l = 0; l < kLayerCount; ++l)
    for (int c = 0; c < 3; ++c)
      EXPECT_EQ(a.planes[l][size_t(c)], b.planes[l][size_t(c)]) << layer_info(Layer(l)).name << " " << c;
  for (int c = 0; c < 3; ++c)
    EXPECT_EQ(a.id[size_t(c)], b.id[size_t(c)]);
}

TEST(Render, IdenticalPixelsForOneTwoThreeAndEightThreads) {
  for (const char *name : {"DamagedHelmet", "MetalRoughSpheresNoTextures", "AlphaBlendModeTest"}) {
    SCOPED_TRACE(name);
    const Scene scene = load_gltf(test::scene_file(name));
    const RenderOutput one = render_with_threads(scene, 1, 320, 180);
    for (int threads : {2, 3, 8}) {
      const RenderOutput many = render_with_threads(scene, threads, 320, 180);
      expect_identical(one.gbuffer, many.gbuffer);
      EXPECT_EQ(one.beauty.rgba, many.beauty.rgba) << threads << " threads";
    }
  }
}

TEST(Render, EveryTestSceneRendersFiniteValues) {
  for (const auto &file : test::all_scene_files()) {
    SCOPED_TRACE(file.string());
    const Scene scene = load_gltf(file);
    RenderSettings s = test::settings(160, 90, 16);
    s.aovs = LayerSet::all();
    RenderStats stats;
    const RenderOutput out = render(scene, s, stats);
    EXPECT_GT(stats.counters["pixels_covered"], 0u);
    for (size_t l = 0; l < kLayerCount; ++l) {
      if (Layer(l) == Layer::Z) continue; // infinity on sky pixels by definition
      for (int c = 0; c < 3; ++c)
        for (float v : out.gbuffer.planes[l][size_t(c)])
          ASSERT_TRUE(std::isfinite(v)) << layer_info(Layer(l)).name;
    }
    for (const auto &plane : out.beauty.rgba)
      for (float v : plane)
        ASSERT_TRUE(std::isfinite(v));
  }
}

int run(const std::string &args) {
  const std::string cmd = std::string(DSR_CLI) + " " + args;
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string slurp(const std::filesystem::path &p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

TEST(Cli, DefaultSceneRendersToExrPngAndStats) {
  const auto dir = test::temp_dir("cli");
  const std::string scene = std::string(DSR_SOURCE_DIR) + "/scenes/default/room.gltf";
  ASSERT_EQ(run("render " + scene + " -o " + (dir / "room.exr").string() + " --png " + (dir / "room.png").string() +
                " --stats " + (dir / "stats.json").string() +
                " --width 160 --height 90 --camera 0 --aov all 2>/dev/null"),
            0);
  EXPECT_GT(std::filesystem::file_size(dir / "room.exr"), 1000u);
  EXPECT_GT(std::filesystem::file_size(dir / "room.png"), 100u);
  const auto stats = nlohmann::json::parse(slurp(dir / "stats.json"));
  for (const char *key : {"load", "bvh", "geometry", "culling", "shading", "shadows", "write", "total"})
    EXPECT_TRUE(stats["timings_ms"].contains(key) && stats["cpu_ms"].contains(key)) << key;
  for (const char *key :
       {"triangles_submitted", "triangles_culled", "triangles_clipped", "triangles_degenerate", "pixels_covered",
        "lights_total", "lights_per_tile_avg", "lights_per_tile_max", "pixel_light_evaluations", "shadow_rays_cast",
        "shadow_rays_skipped", "nonfinite_replaced", "threads"})
    EXPECT_TRUE(stats["counters"].contains(key)) << key;
  EXPECT_EQ(stats["counters"]["triangles_submitted"], 2846);
  const std::string target = stats["run"]["shading_simd_target"];
  EXPECT_TRUE(target == "AVX2" || target == "AVX3") << target;
}

// OpenImageIO (and the hundreds of libraries Debian's build of it links) is opened only by a job
// that needs it: a texture to decode or a PNG to write. The loader's own record (LD_DEBUG=files)
// says which files the process opened.
TEST(Cli, OpenImageIoIsLoadedOnlyWhenAJobNeedsIt) {
  const auto dir = test::temp_dir("cli_image_io");
  const std::string room = std::string(DSR_SOURCE_DIR) + "/scenes/default/room.gltf";
  const std::string helmet = test::scene_file("DamagedHelmet").string();
  const auto opened = [&](const std::string &name, const std::string &args) {
    const std::filesystem::path log = dir / (name + ".log"), stats = dir / (name + ".json");
    const std::string cmd = "LD_DEBUG=files " + std::string(DSR_CLI) + " render " + args +
                            " --width 32 --height 24 --quiet -o " + (dir / (name + ".exr")).string() + " --stats " +
                            stats.string() + " 2> " + log.string();
    EXPECT_EQ(std::system(cmd.c_str()), 0) << name;
    const bool loaded = slurp(log).find("libOpenImageIO") != std::string::npos;
    EXPECT_EQ(nlohmann::json::parse(slurp(stats))["run"]["openimageio"], loaded ? "loaded" : "not loaded") << name;
    return loaded;
  };
  EXPECT_FALSE(opened("untextured", room + " --camera 0"));
  EXPECT_TRUE(opened("png", room + " --camera 0 --png " + (dir / "room.png").string()));
  EXPECT_TRUE(opened("textured", helmet));
  // dsr compare reads EXRs with OpenEXR: two EXRs need no OpenImageIO, a PNG does.
  const std::string exr = (dir / "untextured.exr").string(), log = (dir / "compare.log").string();
  const auto compare_opens = [&](const std::string &files) {
    const std::string cmd = "LD_DEBUG=files " + std::string(DSR_CLI) + " compare " + files + " > /dev/null 2> " + log;
    EXPECT_EQ(std::system(cmd.c_str()), 0) << files;
    return slurp(log).find("libOpenImageIO") != std::string::npos;
  };
  EXPECT_FALSE(compare_opens(exr + " " + exr + " --channels R"));
  const std::string png = (dir / "room.png").string();
  EXPECT_TRUE(compare_opens(png + " " + png + " --display srgb"));
  // Without the module, what needs it fails with one line naming it and the job; the rest works.
  const std::string missing =
      "DSR_IMAGE_IO_MODULE=/nonexistent/libdsr_image_io.so " + std::string(DSR_CLI) + " render ";
  const std::filesystem::path err = dir / "missing.txt";
  EXPECT_EQ(std::system(
                (missing + room + " --camera 0 --width 16 --height 12 -o " + (dir / "m.exr").string() + " 2>/dev/null")
                    .c_str()),
            0);
  const int status = std::system(
      (missing + helmet + " --width 16 --height 12 -o " + (dir / "h.exr").string() + " 2> " + err.string()).c_str());
  EXPECT_EQ(WEXITSTATUS(status), 2);
  EXPECT_NE(slurp(err).find("libdsr_image_io.so: cannot be opened, and decoding the texture"), std::string::npos)
      << slurp(err);
}

// Every lossless compression stores the same pixels; a lossy one is refused for G-buffer layers
// (a reference's layers are compared exactly) and allowed for a beauty alone.
TEST(Cli, ExrCompressionsKeepThePixelsAndLossyOnesSpareTheGBuffer) {
  const auto dir = test::temp_dir("cli_compression");
  const std::string scene = std::string(DSR_SOURCE_DIR) + "/scenes/default/room.gltf --camera 0";
  const auto render_to = [&](const std::string &name, const std::string &options) {
    return run("render " + scene + " --width 40 --height 30 --quiet -o " + (dir / (name + ".exr")).string() + " " +
               options + " 2> " + (dir / (name + ".txt")).string());
  };
  const auto channel = [&](const std::string &name, const char *channel_name, Imf::PixelType type) {
    Imf::InputFile in((dir / (name + ".exr")).c_str());
    std::vector<uint32_t> values(40 * 30); // float bits or uint ids
    Imf::FrameBuffer fb;
    fb.insert(channel_name, Imf::Slice(type, reinterpret_cast<char *>(values.data()), 4, 4 * 40));
    in.setFrameBuffer(fb);
    in.readPixels(0, 29);
    return std::pair{values, in.header().compression()};
  };
  ASSERT_EQ(render_to("zip", "--aov Z,id"), 0);
  const auto [zip_z, zip_kind] = channel("zip", "Z", Imf::FLOAT);
  EXPECT_EQ(zip_kind, Imf::ZIP_COMPRESSION);
  for (const char *c : {"none", "rle", "zips", "piz"}) {
    ASSERT_EQ(render_to(c, std::string("--aov Z,id --compression ") + c), 0) << c;
    EXPECT_EQ(channel(c, "Z", Imf::FLOAT).first, zip_z) << c;
    EXPECT_EQ(channel(c, "id.prim", Imf::UINT).first, channel("zip", "id.prim", Imf::UINT).first) << c;
    EXPECT_EQ(channel(c, "R", Imf::FLOAT).first, channel("zip", "R", Imf::FLOAT).first) << c;
  }
  EXPECT_EQ(channel("none", "Z", Imf::FLOAT).second, Imf::NO_COMPRESSION);
  EXPECT_GT(std::filesystem::file_size(dir / "none.exr"), std::filesystem::file_size(dir / "zip.exr"));
  for (const char *c : {"pxr24", "b44", "dwaa"}) {
    EXPECT_EQ(render_to(std::string("lossy_") + c, std::string("--aov Z --compression ") + c), 2) << c;
    EXPECT_NE(slurp(dir / (std::string("lossy_") + c + ".txt"))
                  .find(std::string("--compression: ") + c + " is lossy: not with the G-buffer layers of --aov (Z;"),
              std::string::npos)
        << slurp(dir / (std::string("lossy_") + c + ".txt"));
    // Refused as the options are read, before the scene is opened: not after rendering.
    const std::string missing = dir / "missing.txt";
    EXPECT_EQ(run("render " + (dir / "no_such_scene.gltf").string() + " --aov Z --compression " + c + " -o " +
                  (dir / "missing.exr").string() + " 2> " + missing),
              2);
    EXPECT_NE(slurp(missing).find("--compression: "), std::string::npos) << slurp(missing);
    EXPECT_EQ(render_to(std::string("beauty_") + c, std::string("--compression ") + c), 0) << c;
  }
  EXPECT_EQ(render_to("unknown", "--compression lzma"), 2);
}

// The deflate level changes the bytes, never the pixels; the default is level 2; a level is
// refused outside 1 to 9 and with a compression that does not deflate.
TEST(Cli, ZipLevelChangesTheSizeNotThePixels) {
  const auto dir = test::temp_dir("cli_zip_level");
  const std::string scene = std::string(DSR_SOURCE_DIR) + "/scenes/default/room.gltf --camera 0";
  const auto render_to = [&](const std::string &name, const std::string &options) {
    return run("render " + scene + " --width 160 --height 120 --aov all --quiet -o " +
               (dir / (name + ".exr")).string() + " " + options + " 2> " + (dir / (name + ".txt")).string());
  };
  const auto pixels = [&](const std::string &name) {
    Imf::InputFile in((dir / (name + ".exr")).c_str());
    std::vector<float> values(160 * 120 * 2);
    Imf::FrameBuffer fb;
    fb.insert("R", Imf::Slice(Imf::FLOAT, reinterpret_cast<char *>(values.data()), 4, 4 * 160));
    fb.insert("N.X", Imf::Slice(Imf::FLOAT, reinterpret_cast<char *>(values.data() + 160 * 120), 4, 4 * 160));
    in.setFrameBuffer(fb);
    in.readPixels(0, 119);
    return values;
  };
  for (const char *c : {"zip", "zips"}) {
    SCOPED_TRACE(c);
    const std::string z = std::string(" --compression ") + c;
    ASSERT_EQ(render_to("default", z), 0);
    ASSERT_EQ(render_to("one", z + " --zip-level 1"), 0);
    ASSERT_EQ(render_to("two", z + " --zip-level 2"), 0);
    ASSERT_EQ(render_to("nine", z + " --zip-level 9"), 0);
    EXPECT_EQ(slurp(dir / "default.exr"), slurp(dir / "two.exr"));
    EXPECT_LT(std::filesystem::file_size(dir / "nine.exr"), std::filesystem::file_size(dir / "one.exr"));
    EXPECT_EQ(pixels("nine"), pixels("one"));
  }
  for (const char *bad : {"--zip-level 0", "--zip-level 10", "--zip-level 5 --compression piz"}) {
    EXPECT_EQ(render_to("bad", bad), 2) << bad;
    EXPECT_NE(slurp(dir / "bad.txt").find("--zip-level"), std::string::npos) << slurp(dir / "bad.txt");
  }
}

TEST(Cli, ThreadCountDoesNotChangeTheFile) {
  const auto dir = test::temp_dir("cli_threads");
  const std::string scene = test::scene_file("DamagedHelmet").string();
  for (int t : {1, 2})
    ASSERT_EQ(run("render " + scene + " -o " + (dir / ("t" + std::to_string(t) + ".exr")).string() +
                  " --width 200 --height 120 --aov all --threads " + std::to_string(t) + " 2>/dev/null"),
              0);
  EXPECT_EQ(slurp(dir / "t1.exr"), slurp(dir / "t2.exr"));
}

TEST(Cli, UsageErrorsExitTwo) {
  const auto dir = test::temp_dir("cli_usage");
  const std::string scene = std::string(DSR_SOURCE_DIR) + "/scenes/default/room.gltf";
  EXPECT_EQ(run("render 2>/dev/null"), 2);
  EXPECT_EQ(run("render " + scene + " -o " + (dir / "x.exr").string() + " --aov nonsense 2>/dev/null"), 2);
  EXPECT_EQ(run("render " + scene + " -o " + (dir / "x.exr").string() + " --camera 9 2>/dev/null"), 2);
  EXPECT_EQ(run("render " + scene + " -o " + (dir / "x.exr").string() + " --eye 1,2 --target 0,0,0 2>/dev/null"), 2);
  EXPECT_EQ(run("render " + scene + " -o " + (dir / "x.exr").string() + " --spp 3 2>/dev/null"), 2);
  EXPECT_EQ(run("render " + scene + " -o " + (dir / "x.exr").string() + " --transparency k-layers=0 2>/dev/null"), 2);
  EXPECT_EQ(run("render " + scene + " -o " + (dir / "x.exr").string() + " --transparency sorted 2>/dev/null"), 2);
  EXPECT_EQ(run("render " + scene + " -o " + (dir / "x.exr").string() + " --filter tent 2>/dev/null"), 2);
  EXPECT_EQ(run("frobnicate 2>/dev/null"), 2);
  EXPECT_FALSE(std::filesystem::exists(dir / "x.exr"));
}

TEST(Cli, MultiSampleTransparentRenderRecordsHowItSampled) {
  const auto dir = test::temp_dir("cli_spp");
  const auto file = dir / "blend.exr";
  ASSERT_EQ(run("render " + test::scene_file("AlphaBlendModeTest").string() + " -o " + file.string() +
                " --width 160 --height 90 --spp 4 --filter gaussian --aov layers,id 2>/dev/null"),
            0);
  Imf::InputFile in(file.c_str());
  const auto *sampling = in.header().findTypedAttribute<Imf::StringAttribute>("dsr:sampling");
  ASSERT_NE(sampling, nullptr);
  EXPECT_NE(sampling->value().find("4 samples, Direct3D 11 standard pattern, Gaussian"), std::string::npos)
      << sampling->value();
  const auto *gbuffer = in.header().findTypedAttribute<Imf::StringAttribute>("dsr:gbuffer");
  ASSERT_NE(gbuffer, nullptr);
  EXPECT_NE(gbuffer->value().find("first sample (at (0.375000, 0.125000)"), std::string::npos) << gbuffer->value();
  ASSERT_NE(in.header().channels().findChannel("layers"), nullptr);
  const Imath::Box2i window = in.header().dataWindow();
  const int w = window.max.x - window.min.x + 1, h = window.max.y - window.min.y + 1;
  std::vector<uint32_t> layers(size_t(w) * size_t(h));
  Imf::FrameBuffer fb;
  fb.insert("layers", Imf::Slice(Imf::UINT, reinterpret_cast<char *>(layers.data()), 4, 4 * size_t(w)));
  in.setFrameBuffer(fb);
  in.readPixels(window.min.y, window.max.y);
  EXPECT_GT(*std::max_element(layers.begin(), layers.end()), 0u);
}

TEST(Cli, GroundTruthSaysWhatItIsAndRefusesSettingsItFixes) {
  const auto dir = test::temp_dir("cli_truth");
  const std::string scene = std::string(DSR_SOURCE_DIR) + "/scenes/default/room.gltf";
  const auto file = dir / "truth.exr";
  ASSERT_EQ(run("render " + scene + " -o " + file.string() + " --width 32 --height 18 --ground-truth 2>/dev/null"), 0);
  Imf::InputFile in(file.c_str());
  const auto *beauty = in.header().findTypedAttribute<Imf::StringAttribute>("dsr:beauty");
  const auto *sampling = in.header().findTypedAttribute<Imf::StringAttribute>("dsr:sampling");
  ASSERT_NE(beauty, nullptr);
  ASSERT_NE(sampling, nullptr);
  for (const char *part : {"ground truth", "double shading", "no light cut-off", "ray-traced shadows"})
    EXPECT_NE(beauty->value().find(part), std::string::npos) << beauty->value();
  EXPECT_NE(sampling->value().find("64 samples"), std::string::npos) << sampling->value();
  EXPECT_NE(sampling->value().find("box filter over the pixel"), std::string::npos) << sampling->value();
  for (const char *conflict : {"--spp 4", "--precision float", "--light-threshold 1e-3", "--shadows none"})
    EXPECT_EQ(
        run("render " + scene + " -o " + (dir / "x.exr").string() + " --ground-truth " + conflict + " 2>/dev/null"), 2)
        << conflict;
}

TEST(Cli, MemoryLimitsRefuseBeforeAllocating) {
  const auto dir = test::temp_dir("cli_memory");
  const std::string scene = std::string(DSR_SOURCE_DIR) + "/scenes/default/room.gltf";
  const auto err = dir / "err.txt";
  // 16384^2 pixels need ~30 GB of planes: refused at once, naming the option, nothing written.
  EXPECT_EQ(run("render " + scene + " -o " + (dir / "x.exr").string() + " --width 16384 --height 16384 --aov all 2> " +
                err.string()),
            2);
  EXPECT_NE(slurp(err).find("--max-memory 8192 MiB"), std::string::npos) << slurp(err);
  EXPECT_FALSE(std::filesystem::exists(dir / "x.exr"));
  // The same render fits when the limit allows it; a small one fails under a 1 MiB limit.
  EXPECT_EQ(run("render " + scene + " -o " + (dir / "y.exr").string() + " --width 600 --height 600 2>/dev/null"), 0);
  EXPECT_EQ(run("render " + scene + " -o " + (dir / "z.exr").string() +
                " --width 600 --height 600 --max-memory 1 2>/dev/null"),
            2);
  // compare: two 600x600 RGBA images are 11.5 MB of float pixels, and the comparison's per-pixel
  // errors (4 channels, the pixel's largest twice, 3 bytes of masks) 9.7 MB more.
  const std::string pair = (dir / "y.exr").string() + " " + (dir / "y.exr").string();
  EXPECT_EQ(run("compare " + pair + " --max-memory 21 > /dev/null 2>&1"), 0);
  EXPECT_EQ(run("compare " + pair + " --max-memory 10 > /dev/null 2> " + err.string()), 2);
  EXPECT_NE(slurp(err).find("--max-memory 10 MiB"), std::string::npos) << slurp(err);
}

// The library names the parameter its caller set; the command line shows the flag instead.
TEST(Cli, LibraryErrorsNameParametersAndTheCliItsFlags) {
  const Scene scene = load_gltf(std::string(DSR_SOURCE_DIR) + "/scenes/default/room.gltf");
  CameraRequest request;
  request.eye = glm::vec3(0.0f, 1.0f, 5.0f);
  request.target = glm::vec3(0.0f, 1.0f, 0.0f);
  request.yfov_degrees = 200.0f;
  try {
    make_camera(scene, request, 8, 8);
    FAIL() << "no error";
  } catch (const Error &e) {
    EXPECT_EQ(std::string(e.what()), "camera.yfov_degrees: must be in (0, 180) degrees");
  }
  const auto dir = test::temp_dir("cli_flags");
  const auto err = dir / "err.txt";
  EXPECT_EQ(run("render " + std::string(DSR_SOURCE_DIR) + "/scenes/default/room.gltf --eye 0,1,5 --target 0,1,0 " +
                "--fov 200 --width 8 --height 8 -o " + (dir / "x.exr").string() + " 2> " + err.string()),
            2);
  EXPECT_EQ(slurp(err), "dsr: --fov: must be in (0, 180) degrees\n");
  EXPECT_EQ(run("render " + std::string(DSR_SOURCE_DIR) + "/scenes/default/room.gltf --eye 0,1,0 --target 0,1,0 " +
                "--width 8 --height 8 -o " + (dir / "x.exr").string() + " 2> " + err.string()),
            2);
  EXPECT_EQ(slurp(err), "dsr: --eye/--target: eye and target coincide\n");
}

TEST(Cli, InfoJsonHasTheCounts) {
  const auto dir = test::temp_dir("cli_info");
  const std::string scene = std::string(DSR_SOURCE_DIR) + "/scenes/default/room.gltf";
  ASSERT_EQ(run("info " + scene + " --json > " + (dir / "info.json").string()), 0);
  const auto info = nlohmann::json::parse(slurp(dir / "info.json"));
  EXPECT_EQ(info["triangles"], 2846);
  EXPECT_EQ(info["instances"], 7);
  EXPECT_EQ(info["lights"], 1);
  EXPECT_EQ(info["cameras"], 1);
  EXPECT_EQ(info["extensions_used"].size(), 2u);
}

} // namespace
} // namespace dsr
