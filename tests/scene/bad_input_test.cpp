// Bad files give a dsr::Error naming the file, the object and the reason (and exit 2 with one
// line on stderr from the CLI), never a crash or an unbounded allocation.
#include <cstdio>
#include <fstream>

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

#include "dsr/error.hpp"
#include "dsr/load_gltf.hpp"
#include "dsr/render.hpp"
#include "limits/memory_budget.hpp"
#include "scene/gltf_fixture.hpp"
#include "test_util.hpp"

namespace dsr {
namespace {

using test::GltfFixture;

// Loads `file` expecting a dsr::Error whose message contains every one of `parts`.
void expect_error(const std::filesystem::path &file, std::initializer_list<std::string> parts) {
  try {
    load_gltf(file);
    ADD_FAILURE() << file << " loaded without error";
  } catch (const Error &e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(file.filename().string()), std::string::npos) << msg;
    for (const std::string &p : parts)
      EXPECT_NE(msg.find(p), std::string::npos) << "'" << p << "' not in: " << msg;
  }
}

// Runs the CLI on `file`: exit status 2 and exactly one line on stderr that names the file.
void expect_cli_error(const std::filesystem::path &file) {
  const auto err = file.parent_path() / "stderr.txt";
  const std::string cmd = std::string(DSR_CLI) + " info '" + file.string() + "' > /dev/null 2> '" + err.string() + "'";
  const int status = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(status)) << cmd;
  EXPECT_EQ(WEXITSTATUS(status), 2) << cmd;
  std::ifstream in(err);
  std::string line, extra;
  std::getline(in, line);
  EXPECT_NE(line.find(file.filename().string()), std::string::npos) << line;
  EXPECT_FALSE(std::getline(in, extra)) << "more than one line: " << extra;
}

// The budget's arithmetic at its edge: exactly the limit fits, one byte more does not, and what
// was charged before counts.
TEST(BadInput, MemoryBudgetRefusesTheFirstBytePastItsLimit) {
  MemoryBudget budget(1000, "--max-memory test");
  EXPECT_NO_THROW(budget.charge(600, "a", "first"));
  EXPECT_NO_THROW(budget.charge(400, "a", "second")); // exactly the limit
  EXPECT_THROW(budget.charge(1, "a", "third"), Error);
  MemoryBudget fresh(1000, "--max-memory test");
  EXPECT_THROW(fresh.charge(1001, "a", "too much"), Error);
  try {
    MemoryBudget named(1 << 20, "--max-memory 1 MiB");
    named.charge(600 << 10, "scene.gltf: buffers[0]", "a buffer");
    named.charge(600 << 10, "scene.gltf: buffers[1]", "a buffer");
    ADD_FAILURE() << "1.2 MiB passed a 1 MiB budget";
  } catch (const Error &e) {
    EXPECT_STREQ(e.what(), "scene.gltf: buffers[1]: a buffer needs 614400 bytes, which with the 614400 bytes "
                           "already allocated passes the limit of 1 MiB (--max-memory 1 MiB)");
  }
}

TEST(BadInput, TheFixtureItselfLoads) {
  const auto file = GltfFixture::triangle().write_gltf(test::temp_dir("ok"), "ok");
  EXPECT_EQ(load_gltf(file).triangle_count(), 1u);
  const auto glb = GltfFixture::triangle().write_glb(test::temp_dir("okglb"), "ok");
  EXPECT_EQ(load_gltf(glb).triangle_count(), 1u);
}

TEST(BadInput, TruncatedGlbAtEveryLength) {
  const auto fixture = GltfFixture::triangle();
  const size_t full = fixture.glb_bytes().size();
  const auto dir = test::temp_dir("trunc");
  for (size_t n = 1; n < full; n += 3) {
    SCOPED_TRACE(n);
    const auto file = fixture.write_glb(dir, "truncated", n);
    EXPECT_THROW(load_gltf(file), Error);
  }
  expect_cli_error(fixture.write_glb(dir, "truncated", full / 2));
}

TEST(BadInput, WrongBufferByteLength) {
  auto f = GltfFixture::triangle();
  f.json["buffers"][0]["byteLength"] = 1000;
  const auto file = f.write_gltf(test::temp_dir("bytelength"), "bytelength");
  expect_error(file, {"data.bin", "1000"}); // tinygltf: "File size mismatch: data.bin, requestedBytes 1000 ..."
  expect_cli_error(file);
}

TEST(BadInput, IndexOutOfRange) {
  auto f = GltfFixture::triangle();
  f.bin[72 + 2] = 7; // second index -> 7, with 3 vertices
  const auto file = f.write_gltf(test::temp_dir("index"), "index");
  expect_error(file, {"meshes[0].primitives[0]", "accessors[2]", "index 7", "out of range"});
  expect_cli_error(file);
}

TEST(BadInput, AccessorOverrunsItsBufferView) {
  auto f = GltfFixture::triangle();
  f.json["accessors"][0]["count"] = 4;
  const auto file = f.write_gltf(test::temp_dir("overrun"), "overrun");
  expect_error(file, {"accessors[0]", "overrun bufferView 0"});
  expect_cli_error(file);
}

TEST(BadInput, CountThatWouldNeedTerabytes) {
  auto f = GltfFixture::triangle();
  f.json["accessors"][0]["count"] = 100000000000000ull; // 1.2 PB of vec3
  expect_error(f.write_gltf(test::temp_dir("huge"), "huge"), {"accessors[0]", "overrun"});
  // Without a bufferView the count alone would size the allocation: refused too.
  f.json["accessors"][0].erase("bufferView");
  const auto file = f.write_gltf(test::temp_dir("huge2"), "huge2");
  expect_error(file, {"accessors[0]", "passes the limit", "limits.max_expansion"});
  expect_cli_error(file);
}

// Bombs: small files that decode to far more than their size. Each is refused before the memory
// is allocated, naming the limit, and loads once the limit is raised (so the limit, not a
// malformation, is what refused it).
TEST(BadInput, AccessorBombIsRefusedUnlessTheExpansionLimitAllowsIt) {
  auto f = GltfFixture::triangle();
  // 6M vertices of zeros (96 MB decoded) from a file of under 1 KB.
  f.json["accessors"][0] = {{"componentType", 5126}, {"count", 6000000}, {"type", "VEC3"}};
  f.json["meshes"][0]["primitives"][0] = {{"attributes", {{"POSITION", 0}}}};
  const auto file = f.write_gltf(test::temp_dir("bomb_accessor"), "bomb");
  expect_error(file, {"accessors[0]", "6000000 elements", "passes the limit", "limits.max_expansion 1024"});
  expect_cli_error(file);
  LoadOptions raised;
  raised.limits.max_expansion = 1000000;
  EXPECT_EQ(load_gltf(file, raised).triangle_count(), 2000000u); // degenerate, but loaded
  raised.limits.max_memory = 50 << 20;                           // the other limit still holds
  try {
    load_gltf(file, raised);
    ADD_FAILURE() << "loaded within 50 MiB";
  } catch (const Error &e) {
    EXPECT_NE(std::string(e.what()).find("limits.max_memory 50 MiB"), std::string::npos) << e.what();
  }
}

TEST(BadInput, InstancingBombIsRefused) {
  auto f = GltfFixture::triangle();
  // One mesh of 100k triangles (1.2 MB of positions, charged) placed by 200 nodes: 20M triangles
  // for the geometry pass, 3.8 GB at kBytesPerInstancedTriangle.
  f.json["accessors"][0] = {{"componentType", 5126}, {"count", 300000}, {"type", "VEC3"}};
  f.json["meshes"][0]["primitives"][0] = {{"attributes", {{"POSITION", 0}}}};
  f.json["scenes"][0]["nodes"] = nlohmann::json::array();
  f.json["nodes"] = nlohmann::json::array();
  for (int i = 0; i < 200; ++i) {
    f.json["nodes"].push_back({{"mesh", 0}});
    f.json["scenes"][0]["nodes"].push_back(i);
  }
  const auto file = f.write_gltf(test::temp_dir("bomb_instances"), "bomb");
  expect_error(file, {"nodes[", "an instance of 100000 triangles", "passes the limit"});
  LoadOptions raised;
  raised.limits.max_expansion = uint64_t(1) << 30;
  EXPECT_EQ(load_gltf(file, raised).triangle_count(), 20000000u);
}

TEST(BadInput, DecompressionBombImageIsRefusedFromItsHeader) {
  // A 4096x4096 PNG of one color: a few kB that decode to 358 MB of texels and mips.
  const auto dir = test::temp_dir("bomb_image");
  auto f = GltfFixture::triangle();
  {
    OIIO::ImageBuf flat(OIIO::ImageSpec(4096, 4096, 3, OIIO::TypeDesc::UINT8));
    OIIO::ImageBufAlgo::fill(flat, {0.5f, 0.5f, 0.5f});
    ASSERT_TRUE(flat.write((dir / "flat.png").string()));
  }
  ASSERT_LT(std::filesystem::file_size(dir / "flat.png"), uint64_t(1) << 20);
  f.json["images"] = {{{"uri", "flat.png"}}};
  f.json["textures"] = {{{"source", 0}}};
  f.json["materials"] = {{{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}}};
  f.json["meshes"][0]["primitives"][0]["material"] = 0;
  const auto file = f.write_gltf(dir, "bomb");
  expect_error(file, {"images[0]", "4096x4096 texture", "passes the limit"});
  LoadOptions raised;
  raised.limits.max_expansion = 1000000;
  EXPECT_EQ(load_gltf(file, raised).mip_chains.size(), 1u);
}

TEST(BadInput, UnsupportedRequiredExtension) {
  auto f = GltfFixture::triangle();
  f.json["extensionsUsed"] = {"KHR_draco_mesh_compression"};
  f.json["extensionsRequired"] = {"KHR_draco_mesh_compression"};
  const auto file = f.write_gltf(test::temp_dir("ext"), "ext");
  expect_error(file, {"extensionsRequired", "KHR_draco_mesh_compression"});
  expect_cli_error(file);
  // Only used (not required): loads, and is listed.
  f.json.erase("extensionsRequired");
  const Scene s = load_gltf(f.write_gltf(test::temp_dir("ext2"), "ext2"));
  EXPECT_EQ(s.extensions_used, std::vector<std::string>{"KHR_draco_mesh_compression"});
}

TEST(BadInput, MissingBinFile) {
  auto f = GltfFixture::triangle();
  const auto dir = test::temp_dir("missing");
  const auto file = f.write_gltf(dir, "missing");
  std::filesystem::remove(dir / "data.bin");
  expect_error(file, {"data.bin"});
  expect_cli_error(file);
}

TEST(BadInput, MissingFileAndNotGltf) {
  const auto dir = test::temp_dir("notgltf");
  expect_error(dir / "nothing.gltf", {"not found"});
  std::ofstream(dir / "garbage.gltf") << "{ this is not json";
  expect_error(dir / "garbage.gltf", {});
  expect_cli_error(dir / "garbage.gltf");
}

TEST(BadInput, NonFiniteVertexIsDroppedAndCounted) {
  auto f = GltfFixture::triangle();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(f.bin.data() + 4, &nan, 4); // vertex 0, y
  const Scene s = load_gltf(f.write_gltf(test::temp_dir("nan"), "nan"));
  EXPECT_EQ(s.counters.nonfinite_triangles_dropped, 1u);
  EXPECT_TRUE(s.primitives[0].indices.empty() || s.primitives[0].indices[0] == s.primitives[0].indices[1]);
}

TEST(BadInput, NodeCycleIsRefused) {
  auto f = GltfFixture::triangle();
  f.json["nodes"] = {{{"mesh", 0}, {"children", {1}}}, {{"children", {0}}}};
  expect_error(f.write_gltf(test::temp_dir("cycle"), "cycle"), {"nodes[0]", "reached twice"});
}

// fuzz/regression/gltf (tools/fuzz.sh replays it under the sanitizers too): every input loads or
// gives a dsr::Error that names the file, and what loads renders.
TEST(BadInput, FuzzRegressionInputsAreAnsweredNotCrashedOn) {
  const std::vector<std::filesystem::path> files = test::fuzz_regression_inputs("gltf");
  for (const auto &file : files) {
    SCOPED_TRACE(file.string());
    try {
      const Scene scene = load_gltf(file);
      RenderSettings settings;
      settings.width = settings.height = 16;
      settings.lighting.shadows = ShadowMethod::None;
      RenderStats stats;
      render(scene, settings, stats);
    } catch (const Error &e) {
      EXPECT_NE(std::string(e.what()).find(file.filename().string()), std::string::npos) << e.what();
    }
  }
  EXPECT_GE(files.size(), 3u);
}

} // namespace
} // namespace dsr
