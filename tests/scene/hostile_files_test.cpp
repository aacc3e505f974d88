// Hostile files that once crashed dsr: nesting as deep as a file can make it, in the node
// hierarchy and in the JSON itself. Each is generated here at 10^5 levels.
#include <cstdlib>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "dsr/error.hpp"
#include "dsr/load_gltf.hpp"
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
  const int rc = std::system((std::string(DSR_CLI) + " " + args + " > /dev/null 2> " + file.string()).c_str());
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

} // namespace
} // namespace dsr
