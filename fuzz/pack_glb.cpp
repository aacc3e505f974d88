// Packs a .gltf with external buffers and images into one self-contained .glb (glTF 2.0 §4.4):
// the fuzzers take one input, so their seeds from ../shared/scenes are packed at run time by
// tools/fuzz.sh. Usage: pack_glb IN.gltf OUT.glb. Written here because tinygltf's writer would
// re-encode the images instead of keeping their bytes.
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace {

std::vector<unsigned char> read_file(const std::filesystem::path &file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error(file.string() + ": cannot read");
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void pad(std::vector<unsigned char> &bytes, unsigned char with) {
  while (bytes.size() % 4)
    bytes.push_back(with);
}

void put_u32(std::vector<unsigned char> &out, uint32_t v) {
  for (int i = 0; i < 4; ++i)
    out.push_back(static_cast<unsigned char>(v >> (8 * i)));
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
    nlohmann::json j = nlohmann::json::parse(text.begin(), text.end());
    std::vector<unsigned char> bin;
    std::vector<size_t> buffer_offset;
    for (auto &buffer : j.value("buffers", nlohmann::json::array())) {
      pad(bin, 0);
      buffer_offset.push_back(bin.size());
      const auto bytes = read_file(dir / buffer.at("uri").get<std::string>());
      bin.insert(bin.end(), bytes.begin(), bytes.end());
    }
    for (auto &view : j["bufferViews"]) {
      const size_t b = view.value("buffer", 0);
      view["byteOffset"] = view.value("byteOffset", size_t(0)) + buffer_offset.at(b);
      view["buffer"] = 0;
    }
    if (j.contains("images"))
      for (auto &image : j["images"]) {
        if (!image.contains("uri")) continue;
        const std::string uri = image["uri"];
        pad(bin, 0);
        const auto bytes = read_file(dir / uri);
        j["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", bin.size()}, {"byteLength", bytes.size()}});
        bin.insert(bin.end(), bytes.begin(), bytes.end());
        image.erase("uri");
        image["bufferView"] = j["bufferViews"].size() - 1;
        image["mimeType"] = uri.ends_with(".png") ? "image/png" : "image/jpeg";
      }
    pad(bin, 0);
    j["buffers"] = {{{"byteLength", bin.size()}}};
    std::string json = j.dump();
    while (json.size() % 4)
      json.push_back(' ');
    std::vector<unsigned char> out;
    put_u32(out, 0x46546C67); // "glTF"
    put_u32(out, 2);
    put_u32(out, uint32_t(12 + 8 + json.size() + 8 + bin.size()));
    put_u32(out, uint32_t(json.size()));
    put_u32(out, 0x4E4F534A); // "JSON"
    out.insert(out.end(), json.begin(), json.end());
    put_u32(out, uint32_t(bin.size()));
    put_u32(out, 0x004E4942); // "BIN"
    out.insert(out.end(), bin.begin(), bin.end());
    std::ofstream(argv[2], std::ios::binary)
        .write(reinterpret_cast<const char *>(out.data()), std::streamsize(out.size()));
  } catch (const std::exception &e) {
    std::fprintf(stderr, "pack_glb: %s: %s\n", argv[1], e.what());
    return 1;
  }
  return 0;
}
