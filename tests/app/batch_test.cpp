// dsr batch: expansion, a failing job, resuming after a kill, --force, and two concurrent shards
// run by GNU parallel.
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "test_util.hpp"

namespace dsr {
namespace {

namespace fs = std::filesystem;

const std::string kRoom = std::string(DSR_SOURCE_DIR) + "/scenes/default/room.gltf";

// A manifest of `count` small renders of the room from slightly different eyes.
fs::path write_manifest(const fs::path &dir, int count, bool with_failures = false) {
  nlohmann::json jobs = nlohmann::json::array();
  for (int i = 0; i < count; ++i)
    jobs.push_back({{"scene", kRoom},
                    {"output", "out/r" + std::to_string(i) + ".exr"},
                    {"width", 48},
                    {"height", 32},
                    {"eye", std::to_string(0.05 * i) + ",1.6,5.5"},
                    {"target", "0,1,-1"}});
  if (with_failures) {
    jobs.push_back({{"scene", "no_such_scene.gltf"}, {"output", "out/missing.exr"}});
    jobs.push_back({{"scene", kRoom}, {"output", "out/no_lights.exr"}, {"lights", "no_such_lights.json"}});
  }
  fs::create_directories(dir);
  const fs::path file = dir / "manifest.json";
  std::ofstream(file) << nlohmann::json{{"jobs", jobs}}.dump(2);
  return file;
}

struct BatchRun {
  int status;
  std::string err;
};

BatchRun batch(const fs::path &manifest, const std::string &options = "") {
  const fs::path err = manifest.parent_path() / "stderr.txt";
  const int rc = std::system(
      (std::string(DSR_CLI) + " batch " + manifest.string() + " " + options + " 2> " + err.string() + " > /dev/null")
          .c_str());
  std::ifstream in(err);
  std::stringstream text;
  text << in.rdbuf();
  return {WEXITSTATUS(rc), text.str()};
}

TEST(Batch, CamerasAndSizesExpandIntoSeveralOutputs) {
  const fs::path dir = test::temp_dir("batch_expand");
  fs::remove_all(dir / "out");
  nlohmann::json jobs = {
      {{"scene", kRoom}, {"output", "out/{camera}.exr"}, {"cameras", {"view"}}, {"sizes", {"32x24", "40x30"}}}};
  std::ofstream(dir / "manifest.json") << nlohmann::json{{"jobs", jobs}}.dump();
  const BatchRun r = batch(dir / "manifest.json");
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(fs::exists(dir / "out/view_32x24.exr")) << r.err;
  EXPECT_TRUE(fs::exists(dir / "out/view_40x30.exr")) << r.err;
}

// Consecutive jobs of one worker reuse the scene, its BVH and the last render's memory (planes
// overwritten whole): each output is byte for byte the render of a fresh process, whatever size
// and layers the job before it had.
TEST(Batch, JobsOfOneSceneLoadItAndBuildItsBvhOnce) {
  const fs::path dir = test::temp_dir("batch_reuse");
  fs::remove_all(dir / "out");
  const char *aovs[3] = {"all", "", "Z,N,albedo"};
  nlohmann::json jobs = nlohmann::json::array();
  for (int i = 0; i < 3; ++i)
    jobs.push_back({{"scene", kRoom},
                    {"output", "out/v" + std::to_string(i) + ".exr"},
                    {"stats", "out/v" + std::to_string(i) + ".json"},
                    {"width", 56 - 8 * i},
                    {"height", 30 + 4 * i},
                    {"aov", aovs[i]}});
  std::ofstream(dir / "manifest.json") << nlohmann::json{{"jobs", jobs}}.dump();
  const BatchRun r = batch(dir / "manifest.json", "--jobs 1");
  ASSERT_EQ(r.status, 0) << r.err;
  for (int i = 0; i < 3; ++i) {
    nlohmann::json stats;
    std::ifstream(dir / ("out/v" + std::to_string(i) + ".json")) >> stats;
    EXPECT_EQ(stats["timings_ms"].contains("bvh"), i == 0) << i;
    EXPECT_EQ(stats["timings_ms"].contains("load"), i == 0) << i;
    EXPECT_EQ(stats["counters"].value("bvh_reused", 0), i == 0 ? 0 : 1) << i;
    EXPECT_GT(stats["counters"]["shadow_rays_cast"].get<uint64_t>(), 0u) << i;
  }
  const auto bytes = [](const fs::path &file) {
    std::ifstream in(file, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), {});
  };
  for (int i = 1; i < 3; ++i) {
    const fs::path solo = dir / ("solo" + std::to_string(i) + ".exr");
    const std::string aov = *aovs[i] ? std::string(" --aov ") + aovs[i] : std::string();
    ASSERT_EQ(std::system((std::string(DSR_CLI) + " render " + kRoom + " --width " + std::to_string(56 - 8 * i) +
                           " --height " + std::to_string(30 + 4 * i) + aov + " -o " + solo.string() + " 2> /dev/null")
                              .c_str()),
              0);
    EXPECT_EQ(bytes(solo), bytes(dir / ("out/v" + std::to_string(i) + ".exr"))) << i;
  }
}

TEST(Batch, AFailingJobDoesNotStopTheOthersAndIsReported) {
  const fs::path dir = test::temp_dir("batch_fail");
  fs::remove_all(dir / "out");
  const BatchRun r = batch(write_manifest(dir, 3, true));
  EXPECT_EQ(r.status, 1);
  for (int i = 0; i < 3; ++i)
    EXPECT_TRUE(fs::exists(dir / ("out/r" + std::to_string(i) + ".exr")));
  EXPECT_NE(r.err.find("3 rendered, 0 up to date, 2 failed"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("no_such_scene.gltf"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("no_such_lights.json"), std::string::npos) << r.err;
}

// A manifest's keys go through the options `dsr render` defines, with their checks and typed
// JSON values: a malformed job is refused before any job renders, naming the job and key.
TEST(Batch, AMalformedJobRefusesTheManifestBeforeAnythingRenders) {
  const fs::path dir = test::temp_dir("batch_malformed");
  const std::pair<nlohmann::json, std::string> cases[] = {
      {{{"brdf", "nope"}}, "jobs[1].brdf: nope not in {spec,simplified}"},
      {{{"frobnicate", 1}}, "jobs[1].frobnicate: is not a dsr render option"},
      {{{"half", "yes"}}, "jobs[1].half: is a flag: true or false"},
      {{{"spp", true}}, "jobs[1].spp: must be a string or a number"},
      {{{"eye", "1,2"}, {"target", "0,0,0"}}, "jobs[1].eye: '1,2' is not X,Y,Z"},
      {{{"aov", "Z,Q"}}, "jobs[1].aov: 'Q' is not a layer"},
      {{{"transparency", "k-layers=0"}}, "jobs[1].transparency: 'k-layers=0': k-layers=N needs"},
      {{{"width", 0}}, "jobs[1].width: Value 0 not in range"},
      {{{"ground-truth", true}, {"spp", 4}}, "jobs[1]: --ground-truth excludes --spp"},
  };
  for (const auto &[options, message] : cases) {
    fs::remove_all(dir);
    fs::create_directories(dir);
    nlohmann::json bad = {{"scene", kRoom}, {"output", "out/bad.exr"}};
    bad.update(options);
    const nlohmann::json jobs = {{{"scene", kRoom}, {"output", "out/good.exr"}, {"width", 16}, {"height", 12}}, bad};
    std::ofstream(dir / "manifest.json") << nlohmann::json{{"jobs", jobs}}.dump();
    const BatchRun r = batch(dir / "manifest.json");
    EXPECT_EQ(r.status, 2) << options;
    EXPECT_NE(r.err.find(message), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir / "out/good.exr")) << options;
  }
}

// Typed values: an X,Y,Z option as a list of numbers, a flag as false, a path relative to the
// manifest (asset-root included); the job renders what the same `dsr render` options render.
TEST(Batch, TypedManifestValuesRenderAsTheirCommandLine) {
  const fs::path dir = test::temp_dir("batch_typed");
  fs::remove_all(dir);
  fs::create_directories(dir / "out");
  fs::copy(fs::path(kRoom).parent_path(), dir / "room");
  const nlohmann::json jobs = {{{"scene", "room/room.gltf"},
                                {"output", "out/typed.exr"},
                                {"asset-root", "room"},
                                {"width", 24},
                                {"height", 16},
                                {"eye", {0.25, 1.6, 5.5}},
                                {"target", "0,1,-1"},
                                {"ambient", {0.1, 0.2, 0.3}},
                                {"half", false},
                                {"no-emission", true}}};
  std::ofstream(dir / "manifest.json") << nlohmann::json{{"jobs", jobs}}.dump();
  const BatchRun r = batch(dir / "manifest.json");
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string cli = std::string(DSR_CLI) + " render " + (dir / "room/room.gltf").string() +
                          " --width 24 --height 16 --eye 0.25,1.6,5.5 --target 0,1,-1 --ambient 0.1,0.2,0.3 "
                          "--no-emission --quiet --asset-root " +
                          (dir / "room").string() + " -o " + (dir / "out/cli.exr").string() + " 2>/dev/null";
  ASSERT_EQ(std::system(cli.c_str()), 0);
  const auto bytes = [](const fs::path &file) {
    std::ifstream in(file, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), {});
  };
  EXPECT_EQ(bytes(dir / "out/typed.exr"), bytes(dir / "out/cli.exr"));
}

TEST(Batch, ResumesAfterAKillAndSkipsWhatIsUpToDate) {
  const fs::path dir = test::temp_dir("batch_resume");
  fs::remove_all(dir / "out");
  const fs::path manifest = write_manifest(dir, 12);
  // Kill the batch as soon as its first output exists.
  const std::string script = std::string(DSR_CLI) + " batch " + manifest.string() +
                             " --jobs 1 2>/dev/null & pid=$!; while [ ! -e " + (dir / "out/r0.exr").string() +
                             " ]; do sleep 0.01; done; kill -9 $pid; wait $pid 2>/dev/null; true";
  ASSERT_EQ(std::system(("sh -c '" + script + "'").c_str()), 0);
  int finished = 0;
  for (const auto &e : fs::directory_iterator(dir / "out")) {
    const std::string name = e.path().filename().string();
    // Only complete files carry a final name; a render cut short leaves at most a hidden temporary.
    if (name[0] != '.') ++finished;
  }
  EXPECT_GE(finished, 1);
  const BatchRun resumed = batch(manifest);
  EXPECT_EQ(resumed.status, 0) << resumed.err;
  EXPECT_NE(resumed.err.find(std::to_string(finished) + " up to date"), std::string::npos) << resumed.err;
  for (int i = 0; i < 12; ++i)
    EXPECT_TRUE(fs::exists(dir / ("out/r" + std::to_string(i) + ".exr")));
  // Everything is up to date now; --force renders it all again.
  EXPECT_NE(batch(manifest).err.find("0 rendered, 12 up to date"), std::string::npos);
  EXPECT_NE(batch(manifest, "--force").err.find("12 rendered, 0 up to date"), std::string::npos);
  // A changed setting makes its job out of date.
  nlohmann::json j;
  std::ifstream(manifest) >> j;
  j["jobs"][3]["width"] = 50;
  std::ofstream(manifest) << j.dump();
  EXPECT_NE(batch(manifest).err.find("1 rendered, 11 up to date"), std::string::npos);
}

// A job is out of date when the lights or setup file it names is edited, though its path and the
// manifest stay the same (the fingerprint once held the path only).
TEST(Batch, AnEditedLightsOrSetupFileMakesItsJobOutOfDate) {
  const fs::path dir = test::temp_dir("batch_lights");
  const fs::path lights = dir / "lights.json", setup = dir / "setup.json";
  auto write_files = [&](double intensity) {
    const nlohmann::json light = {{"type", "point"}, {"position", {0, 2, 0}}, {"intensity", intensity}};
    std::ofstream(lights) << nlohmann::json{{"lights", {light}}}.dump();
    std::ofstream(setup) << nlohmann::json{
        {"camera", {{"position", {0, 1.6, 5.5}}, {"target", {0, 1, -1}}, {"yfov_deg", 45}}},
        {"lights", {light}}}.dump();
  };
  write_files(5.0);
  const nlohmann::json jobs = {
      {{"scene", kRoom},
       {"output", "a.exr"},
       {"width", 32},
       {"height", 24},
       {"camera", "view"},
       {"lights", lights.string()}},
      {{"scene", kRoom}, {"output", "b.exr"}, {"width", 32}, {"height", 24}, {"setup", setup.string()}}};
  const fs::path manifest = dir / "manifest.json";
  std::ofstream(manifest) << nlohmann::json{{"jobs", jobs}}.dump();
  ASSERT_EQ(batch(manifest).status, 0);
  EXPECT_NE(batch(manifest).err.find("0 rendered, 2 up to date"), std::string::npos);
  write_files(6.0);
  const BatchRun edited = batch(manifest);
  EXPECT_NE(edited.err.find("2 rendered, 0 up to date"), std::string::npos) << edited.err;
}

TEST(Batch, TwoShardsUnderGnuParallelProduceEveryOutputOnce) {
  if (std::system("command -v parallel > /dev/null 2>&1") != 0)
    GTEST_SKIP() << "GNU parallel is not installed (Debian package 'parallel'; tools/install-deps.sh installs it)";
  const fs::path dir = test::temp_dir("batch_shards");
  fs::remove_all(dir / "out");
  const fs::path manifest = write_manifest(dir, 9);
  const std::string cmd = "parallel --will-cite -j 2 '" + std::string(DSR_CLI) + " batch " + manifest.string() +
                          " --jobs 1 --shard {}/2 2> " + (dir / "shard{}.txt").string() + "' ::: 1 2";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  int rendered = 0;
  for (int s = 1; s <= 2; ++s) {
    std::ifstream in(dir / ("shard" + std::to_string(s) + ".txt"));
    std::stringstream text;
    text << in.rdbuf();
    const std::string t = text.str();
    const size_t at = t.find(" rendered,");
    ASSERT_NE(at, std::string::npos) << t;
    const size_t start = t.rfind(' ', at - 1) + 1;
    rendered += std::stoi(t.substr(start, at - start));
  }
  EXPECT_EQ(rendered, 9); // 5 + 4: each job once, none twice
  for (int i = 0; i < 9; ++i)
    EXPECT_TRUE(fs::exists(dir / ("out/r" + std::to_string(i) + ".exr")));
}

// Shard I of N runs exactly the jobs whose index in the expanded manifest is I - 1 modulo N (a
// complement of them would also cover every output once across all shards).
TEST(Batch, AShardRunsTheJobsOfItsResidue) {
  const fs::path dir = test::temp_dir("batch_one_shard");
  fs::remove_all(dir / "out");
  const fs::path manifest = write_manifest(dir, 7);
  EXPECT_NE(batch(manifest, "--jobs 1 --shard 2/3").err.find("2 rendered"), std::string::npos);
  for (int i = 0; i < 7; ++i)
    EXPECT_EQ(fs::exists(dir / ("out/r" + std::to_string(i) + ".exr")), i % 3 == 1) << "job " << i;
}

// The fingerprint holds the files the loader reads: a percent-encoded URI by its decoded name,
// and a .glb's external buffer.
TEST(Batch, EditedFilesBehindEncodedUrisAndGlbsMakeTheirJobsOutOfDate) {
  const fs::path dir = test::temp_dir("batch_uris");
  std::ifstream in(kRoom);
  nlohmann::json room = nlohmann::json::parse(in);
  const fs::path bin = fs::path(kRoom).parent_path() / room["buffers"][0]["uri"].get<std::string>();
  fs::copy_file(bin, dir / "room buffer.bin", fs::copy_options::overwrite_existing);
  room["buffers"][0]["uri"] = "room%20buffer.bin";
  std::ofstream(dir / "encoded.gltf") << room.dump();
  // The same JSON as a .glb without a BIN chunk: its buffer stays external.
  std::string text = room.dump();
  text.append((4 - text.size() % 4) % 4, ' ');
  const uint32_t header[5] = {0x46546C67u, 2u, uint32_t(12 + 8 + text.size()), uint32_t(text.size()), 0x4E4F534Au};
  {
    std::ofstream glb(dir / "external.glb", std::ios::binary);
    glb.write(reinterpret_cast<const char *>(header), sizeof(header));
    glb.write(text.data(), std::streamsize(text.size()));
  }
  const nlohmann::json jobs = {
      {{"scene", "encoded.gltf"}, {"output", "a.exr"}, {"width", 24}, {"height", 16}, {"camera", "view"}},
      {{"scene", "external.glb"}, {"output", "b.exr"}, {"width", 24}, {"height", 16}, {"camera", "view"}}};
  const fs::path manifest = dir / "manifest.json";
  std::ofstream(manifest) << nlohmann::json{{"jobs", jobs}}.dump();
  const BatchRun first = batch(manifest);
  ASSERT_EQ(first.status, 0) << first.err;
  EXPECT_NE(batch(manifest).err.find("0 rendered, 2 up to date"), std::string::npos);
  // The lowest bit of the buffer's first byte changes (a position's last mantissa bit): both
  // jobs are stale.
  {
    std::fstream f(dir / "room buffer.bin", std::ios::in | std::ios::out | std::ios::binary);
    const char c = char(f.get());
    f.seekp(0);
    f.put(char(c ^ 1));
  }
  const BatchRun edited = batch(manifest);
  EXPECT_NE(edited.err.find("2 rendered, 0 up to date"), std::string::npos) << edited.err;
}

// A manifest's "cameras" may mix glTF camera names and camera objects (named for {camera}); an
// object renders what the same camera on the command line does.
TEST(Batch, CameraObjectsInAManifest) {
  const fs::path dir = test::temp_dir("batch_camera_objects");
  const nlohmann::json front = {
      {"name", "front"}, {"position", {0.5, 1.6, 5.5}}, {"target", {0, 1, -1}}, {"yfov_deg", 50}};
  const nlohmann::json jobs = {
      {{"scene", kRoom}, {"output", "out/{camera}.exr"}, {"width", 32}, {"height", 24}, {"cameras", {"view", front}}}};
  const fs::path manifest = dir / "manifest.json";
  std::ofstream(manifest) << nlohmann::json{{"jobs", jobs}}.dump();
  const BatchRun r = batch(manifest);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(fs::exists(dir / "out/view.exr"));
  ASSERT_TRUE(fs::exists(dir / "out/front.exr"));
  const std::string same = (dir / "same.exr").string();
  ASSERT_EQ(
      std::system((std::string(DSR_CLI) + " render " + kRoom +
                   " --width 32 --height 24 --eye 0.5,1.6,5.5 --target 0,1,-1 --fov 50 -o " + same + " 2>/dev/null")
                      .c_str()),
      0);
  EXPECT_EQ(std::system((std::string(DSR_CLI) + " compare " + (dir / "out/front.exr").string() + " " + same +
                         " --all-pixels --max-abs 0 > /dev/null")
                            .c_str()),
            0);
  // An object without a name cannot be told apart in the outputs.
  nlohmann::json bad = jobs;
  bad[0]["cameras"] = {nlohmann::json{{"position", {0, 1, 5}}, {"target", {0, 1, 0}}, {"yfov_deg", 40}}};
  std::ofstream(manifest) << nlohmann::json{{"jobs", bad}}.dump();
  const BatchRun refused = batch(manifest);
  EXPECT_EQ(refused.status, 2) << refused.err;
  EXPECT_NE(refused.err.find("needs a \"name\""), std::string::npos) << refused.err;
}

// Every output path of an expanding job is expanded; two jobs writing one file are refused before
// anything renders, naming both.
TEST(Batch, ExpandedOutputsAndCollisions) {
  const fs::path dir = test::temp_dir("batch_collisions");
  const nlohmann::json a = {{"name", "a"}, {"position", {0.5, 1.6, 5.5}}, {"target", {0, 1, -1}}, {"yfov_deg", 50}};
  const nlohmann::json b = {{"name", "b"}, {"position", {-0.5, 1.6, 5.5}}, {"target", {0, 1, -1}}, {"yfov_deg", 50}};
  nlohmann::json jobs = {{{"scene", kRoom},
                          {"output", "out/{camera}.exr"},
                          {"stats", "out/{camera}.json"},
                          {"png", "out/{camera}.png"},
                          {"width", 24},
                          {"height", 16},
                          {"cameras", {a, b}}}};
  const fs::path manifest = dir / "manifest.json";
  std::ofstream(manifest) << nlohmann::json{{"jobs", jobs}}.dump();
  const BatchRun r = batch(manifest);
  ASSERT_EQ(r.status, 0) << r.err;
  for (const char *name : {"a.exr", "a.json", "a.png", "b.exr", "b.json", "b.png"})
    EXPECT_TRUE(fs::exists(dir / "out" / name)) << name;
  // Two jobs, one output (once named through "./"): refused, nothing rendered.
  jobs.push_back({{"scene", kRoom}, {"output", "./out/x.exr"}, {"width", 24}, {"height", 16}});
  jobs.push_back({{"scene", kRoom}, {"output", "out/x.exr"}, {"width", 32}, {"height", 16}});
  std::ofstream(manifest) << nlohmann::json{{"jobs", jobs}}.dump();
  const BatchRun refused = batch(manifest, "--jobs 2");
  EXPECT_EQ(refused.status, 2) << refused.err;
  EXPECT_NE(refused.err.find("both write"), std::string::npos) << refused.err;
  EXPECT_FALSE(fs::exists(dir / "out/x.exr"));
}

// Resume trusts only complete outputs: an EXR whose header is intact but whose pixels are cut
// off, or a job whose PNG is missing, is rendered again.
TEST(Batch, ResumeRerendersIncompleteOutputs) {
  const fs::path dir = test::temp_dir("batch_incomplete");
  const nlohmann::json jobs = {
      {{"scene", kRoom}, {"output", "a.exr"}, {"width", 64}, {"height", 48}, {"camera", "view"}},
      {{"scene", kRoom}, {"output", "b.exr"}, {"png", "b.png"}, {"width", 64}, {"height", 48}, {"camera", "view"}}};
  const fs::path manifest = dir / "manifest.json";
  std::ofstream(manifest) << nlohmann::json{{"jobs", jobs}}.dump();
  ASSERT_EQ(batch(manifest).status, 0);
  EXPECT_NE(batch(manifest).err.find("0 rendered, 2 up to date"), std::string::npos);
  fs::resize_file(dir / "a.exr", fs::file_size(dir / "a.exr") - 100); // the last chunk cut off
  fs::remove(dir / "b.png");
  const BatchRun resumed = batch(manifest);
  EXPECT_NE(resumed.err.find("2 rendered, 0 up to date"), std::string::npos) << resumed.err;
  EXPECT_TRUE(fs::exists(dir / "b.png"));
}

} // namespace
} // namespace dsr
