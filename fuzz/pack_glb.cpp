// Packs a .gltf with external buffers and images into one self-contained .glb (glTF 2.0 §4.4):
// the fuzzers take one input, so their seeds from the repository's scenes are packed at run time by
// tools/fuzz.sh. Usage: pack_glb IN.gltf OUT.glb. Written here because tinygltf's writer would
// re-encode the images instead of keeping their bytes; the GLB container is the tests' own
// (tests/scene/gltf_fixture.hpp).
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "scene/gltf_fixture.hpp"

namespace {

std::vector<unsigned char> read_file(const std::filesystem::path &file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error(file.string() + ": cannot read");
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

} // namespace

int main(int argc, char **argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: pack_glb IN.gltf OUT.glb\n");
    return 2;
  }
  try {
    const std::filesystem::path in = argv[1], dir = in.parent_path();
    const auto text = read_file(in);
    dsr::test::GltfFixture glb;
    glb.json = nlohmann::json::parse(text.begin(), text.end());
    nlohmann::json &j = glb.json;
    std::vector<size_t> buffer_offset;
    for (const auto &buffer : j.value("buffers", nlohmann::json::array())) {
      const auto bytes = read_file(dir / buffer.at("uri").get<std::string>());
      buffer_offset.push_back(glb.append(bytes.data(), bytes.size()));
    }
    for (auto &view : j["bufferViews"]) {
      view["byteOffset"] = view.value("byteOffset", size_t(0)) + buffer_offset.at(view.value("buffer", size_t(0)));
      view["buffer"] = 0;
    }
    if (j.contains("images"))
      for (auto &image : j["images"]) {
        if (!image.contains("uri")) continue;
        const std::string uri = image["uri"];
        const auto bytes = read_file(dir / uri);
        const size_t offset = glb.append(bytes.data(), bytes.size());
        j["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", offset}, {"byteLength", bytes.size()}});
        image.erase("uri");
        image["bufferView"] = j["bufferViews"].size() - 1;
        image["mimeType"] = uri.ends_with(".png") ? "image/png" : "image/jpeg";
      }
    j["buffers"] = {{{"byteLength", glb.bin.size()}}};
    const std::vector<unsigned char> out = glb.glb_bytes();
    std::ofstream(argv[2], std::ios::binary)
        .write(reinterpret_cast<const char *>(out.data()), std::streamsize(out.size()));
  } catch (const std::exception &e) {
    std::fprintf(stderr, "pack_glb: %s: %s\n", argv[1], e.what());
    return 1;
  }
  return 0;
}
