// Hostile files that once crashed dsr: nesting as deep as a file can make it, in the node
// hierarchy and in the JSON itself. Each is generated here at 10^5 levels.
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <sys/stat.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "dsr/error.hpp"
#include "dsr/load_gltf.hpp"
#include "limits/json_depth.hpp"
#include "test_util.hpp"

namespace dsr {
namespace {

namespace fs = std::filesystem;

constexpr int kLevels = 100000;

fs::path write_text(const std::string &name, const std::string &text) {
  const fs::path file = test::temp_dir("hostile") / name;
  std::ofstream(file, std::ios::binary) << text;
  return file;
}

int run(const std::string &args, std::string *err) {
  const fs::path file = test::temp_dir("hostile") / "stderr.txt";
  const int rc =
      std::system(("timeout 60 " + std::string(DSR_CLI) + " " + args + " > /dev/null 2> " + file.string()).c_str());
  std::ifstream in(file);
  std::stringstream text;
  text << in.rdbuf();
  *err = text.str();
  return WEXITSTATUS(rc);
}

// A chain of 10^5 nodes, each the child of the one before and translated by 1e-5 along x, with a
// triangle on the last: the traversal reaches it with every translation applied, on any stack.
TEST(HostileFiles, ANodeChainOfAHundredThousandLevelsLoads) {
  std::ostringstream j;
  j << R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[)";
  for (int i = 0; i < kLevels; ++i) {
    j << (i ? "," : "") << R"({"translation":[0.00001,0,0])";
    if (i + 1 < kLevels)
      j << R"(,"children":[)" << i + 1 << "]";
    else
      j << R"(,"mesh":0)";
    j << "}";
  }
  // One triangle: positions (0,0,0), (1,0,0), (0,1,0) as a data URI (36 bytes, base64).
  j << R"(],"meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],"accessors":[{"bufferView":0,)"
    << R"("componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}],)"
    << R"("bufferViews":[{"buffer":0,"byteLength":36}],"buffers":[{"byteLength":36,)"
    << R"("uri":"data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAA"}]})";
  const fs::path file = write_text("chain.gltf", j.str());
  const Scene scene = load_gltf(file);
  ASSERT_EQ(scene.instances.size(), 1u);
  EXPECT_NEAR(scene.instances[0].world[3][0], 1.0f, 1e-3f); // 10^5 x 1e-5
  std::string err;
  EXPECT_EQ(run("render " + file.string() + " --width 16 --height 12 -o " +
                    (test::temp_dir("hostile") / "chain.exr").string(),
                &err),
            0)
      << err;
}

// The depth limit at its edge: 256 levels parse, 257 do not; brackets in strings do not count.
TEST(HostileFiles, JsonDepthLimitIsTwoHundredFiftySixLevels) {
  const auto nested = [](int levels) { return std::string(size_t(levels), '[') + std::string(size_t(levels), ']'); };
  EXPECT_NO_THROW(check_json_depth(nested(256), "ok.json"));
  EXPECT_THROW(check_json_depth(nested(257), "deep.json"), Error);
  EXPECT_NO_THROW(check_json_depth("[\"" + std::string(1000, '[') + "\"]", "strings.json"));
}

// 10^5 nested arrays in a node's extras (40 kB would do to crash a recursive parser), and the same
// depth in a lights file and a batch manifest: one line naming the file and the depth, exit 2.
TEST(HostileFiles, JsonNestedAHundredThousandLevelsIsRefused) {
  const std::string deep = std::string(kLevels, '[') + std::string(kLevels, ']');
  const fs::path gltf =
      write_text("deep.gltf",
                 R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"extras":)" + deep + "}]}");
  try {
    load_gltf(gltf);
    FAIL() << "a 10^5-deep JSON was parsed";
  } catch (const Error &e) {
    EXPECT_NE(std::string(e.what()).find("deep.gltf: JSON nests more than 256 levels deep"), std::string::npos)
        << e.what();
  }
  // Brackets inside strings are not nesting.
  const fs::path quoted = write_text("quoted.gltf", R"({"asset":{"version":"2.0","generator":")" +
                                                        std::string(1000, '[') + R"("},"nodes":[{}]})");
  EXPECT_NO_THROW(load_gltf(quoted));
  const fs::path dir = test::temp_dir("hostile");
  const std::string room = std::string(DSR_SOURCE_DIR) + "/scenes/default/room.gltf";
  const fs::path lights = write_text("lights.json", R"({"lights":[{"type":"point","extras":)" + deep + "}]}");
  const fs::path manifest =
      write_text("manifest.json", R"({"jobs":[{"scene":"x.gltf","output":"x.exr","x":)" + deep + "}]}");
  std::string err;
  for (const auto &[args, name] :
       {std::pair{"render " + gltf.string() + " -o " + (dir / "a.exr").string(), std::string("deep.gltf")},
        std::pair{"render " + room + " --lights " + lights.string() + " -o " + (dir / "b.exr").string(),
                  std::string("lights.json")},
        std::pair{"batch " + manifest.string(), std::string("manifest.json")}}) {
    SCOPED_TRACE(args);
    EXPECT_EQ(run(args, &err), 2) << err;
    EXPECT_NE(err.find(name + ": JSON nests more than 256 levels deep"), std::string::npos) << err;
    EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
  }
}

// A one-triangle glTF in its own folder whose buffer is `uri` (36 bytes), and optionally an image.
fs::path triangle_scene(const std::string &name, const std::string &uri, const std::string &image_uri = "") {
  const fs::path dir = test::temp_dir("hostile") / name;
  fs::create_directories(dir);
  nlohmann::json j = {{"asset", {{"version", "2.0"}}},
                      {"scene", 0},
                      {"scenes", {{{"nodes", {0}}}}},
                      {"nodes", {{{"mesh", 0}}}},
                      {"meshes", {{{"primitives", {{{"attributes", {{"POSITION", 0}}}}}}}}},
                      {"accessors",
                       {{{"bufferView", 0},
                         {"componentType", 5126},
                         {"count", 3},
                         {"type", "VEC3"},
                         {"min", {0, 0, 0}},
                         {"max", {1, 1, 0}}}}},
                      {"bufferViews", {{{"buffer", 0}, {"byteLength", 36}}}},
                      {"buffers", {{{"byteLength", 36}, {"uri", uri}}}}};
  if (!image_uri.empty()) j["images"] = {{{"uri", image_uri}}};
  const fs::path file = dir / "scene.gltf";
  std::ofstream(file) << j.dump();
  return file;
}

void write_triangle_buffer(const fs::path &file) {
  const float p[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  std::ofstream(file, std::ios::binary).write(reinterpret_cast<const char *>(p), sizeof(p));
}

// Files outside the scene's folder are refused however they are named (../, %2e%2e, a symlink),
// naming the URI and the options that allow them; the options allow them.
TEST(HostileFiles, UrisThatLeaveTheSceneFolderAreRefused) {
  const fs::path outside = test::temp_dir("hostile") / "outside.bin";
  write_triangle_buffer(outside);
  const fs::path symlinked = triangle_scene("symlink", "link.bin");
  fs::remove(symlinked.parent_path() / "link.bin");
  fs::create_symlink(outside, symlinked.parent_path() / "link.bin");
  for (const fs::path &scene :
       {triangle_scene("dotdot", "../outside.bin"), triangle_scene("encoded", "%2e%2e/outside.bin"), symlinked,
        triangle_scene("absolute", outside.string())}) {
    SCOPED_TRACE(scene.string());
    try {
      load_gltf(scene);
      FAIL() << "a file outside the scene's folder was read";
    } catch (const Error &e) {
      const std::string m = e.what();
      EXPECT_TRUE(m.find("resolves outside the scene's folder") != std::string::npos ||
                  m.find("is an absolute path") != std::string::npos)
          << m;
      EXPECT_NE(m.find("--allow-outside-files"), std::string::npos) << m;
      // Nothing about the file's size; the temporary folder's name holds the process id, so it is
      // taken out first.
      std::string without_paths = m;
      const std::string root = test::temp_dir("hostile").string();
      for (size_t at; (at = without_paths.find(root)) != std::string::npos;)
        without_paths.erase(at, root.size());
      EXPECT_EQ(without_paths.find("36"), std::string::npos) << m;
    }
    LoadOptions allowed;
    allowed.allow_outside_files = true;
    EXPECT_EQ(load_gltf(scene, allowed).instances.size(), 1u);
    if (scene.parent_path().filename() == "absolute") continue; // no root holds it but /
    LoadOptions widened;
    widened.asset_root = test::temp_dir("hostile");
    EXPECT_EQ(load_gltf(scene, widened).instances.size(), 1u);
  }
  // The CLI: one line, exit 2.
  std::string err;
  EXPECT_EQ(run("render " + triangle_scene("cli", "../outside.bin").string() + " --width 8 --height 8 -o " +
                    (test::temp_dir("hostile") / "x.exr").string(),
                &err),
            2);
  EXPECT_NE(err.find("'../outside.bin' resolves outside"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(test::temp_dir("hostile") / "x.exr"));
}

// A URI missing from the scene's folder is not looked up in the working directory.
TEST(HostileFiles, NoWorkingDirectoryFallback) {
  const fs::path scene = triangle_scene("nofallback", "buffer.bin");
  const fs::path cwd = test::temp_dir("hostile") / "cwd";
  fs::create_directories(cwd);
  write_triangle_buffer(cwd / "buffer.bin");
  std::string err;
  EXPECT_EQ(run("info " + scene.string() + " 2>&1 | cat >&2; cd " + cwd.string() + " && " + DSR_CLI + " info " +
                    scene.string(),
                &err),
            2);
  EXPECT_NE(err.find("buffer.bin"), std::string::npos) << err;
}

// FIFOs, devices and directories are never opened, so nothing blocks: an unused image naming a
// FIFO, a buffer naming /dev/zero or a directory give an error at once.
TEST(HostileFiles, NonRegularFilesAreRefusedWithoutBlocking) {
  const fs::path fifo_scene = triangle_scene("fifo", "buffer.bin", "pipe.png");
  write_triangle_buffer(fifo_scene.parent_path() / "buffer.bin");
  ASSERT_EQ(::mkfifo((fifo_scene.parent_path() / "pipe.png").c_str(), 0600), 0);
  const fs::path dir_scene = triangle_scene("directory", "sub");
  fs::create_directories(dir_scene.parent_path() / "sub");
  const fs::path zero_scene = triangle_scene("devzero", "zero.bin");
  fs::create_symlink("/dev/zero", zero_scene.parent_path() / "zero.bin");
  for (const fs::path &scene : {fifo_scene, dir_scene, zero_scene}) {
    SCOPED_TRACE(scene.string());
    std::string err;
    // `timeout` turns a hang into exit 124.
    EXPECT_EQ(run("render " + scene.string() + " --width 8 --height 8 -o " +
                      (scene.parent_path() / "out.exr").string() + " --allow-outside-files",
                  &err),
              2)
        << err;
    EXPECT_NE(err.find("is not a regular file"), std::string::npos) << err;
  }
}

// A tiny glTF naming a 1.5 GB (sparse) file is refused before the file is read, by the memory limit.
TEST(HostileFiles, AHugeExternalFileIsRefusedBeforeItIsRead) {
  const fs::path scene = triangle_scene("huge", "huge.bin");
  { std::ofstream(scene.parent_path() / "huge.bin").put('\0'); }
  fs::resize_file(scene.parent_path() / "huge.bin", uint64_t(1536) << 20);
  LoadOptions small;
  small.limits.max_memory = uint64_t(16) << 20;
  try {
    load_gltf(scene, small);
    FAIL() << "a 1.5 GB file was read under a 16 MiB limit";
  } catch (const Error &e) {
    EXPECT_NE(std::string(e.what()).find("'huge.bin' names a file larger than what the memory limit leaves"),
              std::string::npos)
        << e.what();
  }
}

// An output that names an input of the same command, or another output, is refused before
// anything is written.
TEST(HostileFiles, OutputsThatNameInputsAreRefused) {
  const fs::path dir = test::temp_dir("hostile") / "clobber";
  fs::create_directories(dir);
  const fs::path scene = triangle_scene("clobber_scene", "buffer.bin");
  write_triangle_buffer(scene.parent_path() / "buffer.bin");
  const std::string before = [&] {
    std::ifstream in(scene);
    std::stringstream t;
    t << in.rdbuf();
    return t.str();
  }();
  const std::string exr = (dir / "a.exr").string();
  std::string err;
  for (const std::string &args :
       {"render " + scene.string() + " --width 8 --height 8 -o " + scene.string(),
        "render " + scene.string() + " --width 8 --height 8 -o " + (scene.parent_path() / "buffer.bin").string(),
        "render " + scene.string() + " --width 8 --height 8 -o " + exr + " --stats " + exr,
        "render " + scene.string() + " --width 8 --height 8 -o " + exr + " --png " + scene.string()}) {
    SCOPED_TRACE(args);
    EXPECT_EQ(run(args, &err), 2) << err;
    EXPECT_NE(err.find("refused"), std::string::npos) << err;
  }
  ASSERT_EQ(run("render " + scene.string() + " --width 8 --height 8 -o " + exr, &err), 0) << err;
  EXPECT_EQ(run("compare " + exr + " " + exr + " --heatmap " + exr, &err), 2) << err;
  EXPECT_NE(err.find("--heatmap names TEST"), std::string::npos) << err;
  std::ifstream in(scene);
  std::stringstream after;
  after << in.rdbuf();
  EXPECT_EQ(after.str(), before); // the scene untouched
  EXPECT_EQ(fs::file_size(scene.parent_path() / "buffer.bin"), 36u);
}

// Text from a file reaches the terminal with its control characters escaped: an escape sequence
// or a newline in a material's alphaMode cannot clear the screen or forge a line.
TEST(HostileFiles, ControlCharactersFromAFileAreEscaped) {
  const fs::path scene = triangle_scene("control", "buffer.bin");
  write_triangle_buffer(scene.parent_path() / "buffer.bin");
  nlohmann::json j;
  {
    std::ifstream in(scene);
    j = nlohmann::json::parse(in);
  }
  j["materials"] = {{{"alphaMode", "\x1b[2J\ndsr: PASSED"}}};
  j["meshes"][0]["primitives"][0]["material"] = 0;
  std::ofstream(scene) << j.dump();
  std::string err;
  EXPECT_EQ(
      run("render " + scene.string() + " --width 8 --height 8 -o " + (scene.parent_path() / "x.exr").string(), &err),
      2);
  EXPECT_EQ(err.find('\x1b'), std::string::npos) << err;
  EXPECT_NE(err.find("\\x1b[2J\\x0adsr: PASSED"), std::string::npos) << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
}

// A lights file is charged to --max-memory before it is parsed.
TEST(HostileFiles, ALargeLightsFileIsChargedToTheMemoryLimit) {
  std::string lights = R"({"lights":[)";
  for (int i = 0; i < 20000; ++i)
    lights += std::string(i ? "," : "") + R"({"type":"point","position":[0,1,0],"intensity":1})";
  lights += "]}";
  const fs::path file = write_text("many_lights.json", lights); // about 1 MB
  const std::string room = std::string(DSR_SOURCE_DIR) + "/scenes/default/room.gltf";
  const std::string out = (test::temp_dir("hostile") / "lights.exr").string();
  std::string err;
  EXPECT_EQ(run("render " + room + " --camera view --width 8 --height 8 --lights " + file.string() +
                    " --max-memory 8 -o " + out,
                &err),
            2);
  EXPECT_NE(err.find("many_lights.json: a lights file of"), std::string::npos) << err;
  EXPECT_NE(err.find("--max-memory 8 MiB"), std::string::npos) << err;
  EXPECT_EQ(run("render " + room + " --camera view --width 8 --height 8 --shadows none --lights " + file.string() +
                    " -o " + out,
                &err),
            0)
      << err;
}

// A missing image is said to be missing, not "not a PNG or JPEG image".
TEST(HostileFiles, AMissingImageIsNamedAsMissing) {
  const fs::path scene = triangle_scene("missing_image", "buffer.bin", "missing.png");
  write_triangle_buffer(scene.parent_path() / "buffer.bin");
  nlohmann::json j;
  {
    std::ifstream in(scene);
    j = nlohmann::json::parse(in);
  }
  j["textures"] = {{{"source", 0}}};
  j["materials"] = {{{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}}};
  j["meshes"][0]["primitives"][0]["material"] = 0;
  std::ofstream(scene) << j.dump();
  try {
    load_gltf(scene);
    FAIL() << "a missing image was accepted";
  } catch (const Error &e) {
    EXPECT_NE(std::string(e.what()).find("images[0]: the URI 'missing.png' names no file in the scene's folder"),
              std::string::npos)
        << e.what();
  }
}

} // namespace
} // namespace dsr
