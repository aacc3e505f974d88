// A small glTF written by the tests themselves: one triangle (or more) with a separate .bin,
// as JSON that a test can break in one place before writing it out.
#pragma once

#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace dsr::test {

struct GltfFixture {
  nlohmann::json json;
  std::vector<unsigned char> bin;

  // One triangle: POSITION (3 x vec3 float), NORMAL, unsigned short indices.
  static GltfFixture triangle() {
    GltfFixture f;
    const float positions[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    const float normals[9] = {0, 0, 1, 0, 0, 1, 0, 0, 1};
    const uint16_t indices[3] = {0, 1, 2};
    f.append(positions, sizeof positions);
    f.append(normals, sizeof normals);
    f.append(indices, sizeof indices);
    f.json = nlohmann::json::parse(R"({
      "asset": {"version": "2.0"},
      "scene": 0,
      "scenes": [{"nodes": [0]}],
      "nodes": [{"mesh": 0, "name": "tri"}],
      "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}, "indices": 2}]}],
      "accessors": [
        {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]},
        {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC3"},
        {"bufferView": 2, "componentType": 5123, "count": 3, "type": "SCALAR"}],
      "bufferViews": [
        {"buffer": 0, "byteOffset": 0, "byteLength": 36},
        {"buffer": 0, "byteOffset": 36, "byteLength": 36},
        {"buffer": 0, "byteOffset": 72, "byteLength": 6}],
      "buffers": [{"uri": "data.bin", "byteLength": 78}]
    })");
    return f;
  }

  // Appends bytes (4-byte aligned) and returns their offset.
  size_t append(const void *data, size_t size) {
    while (bin.size() % 4)
      bin.push_back(0);
    const size_t offset = bin.size();
    bin.resize(offset + size);
    std::memcpy(bin.data() + offset, data, size);
    return offset;
  }

  std::filesystem::path write_gltf(const std::filesystem::path &dir, const std::string &name) const {
    std::filesystem::create_directories(dir);
    std::ofstream(dir / (name + ".gltf")) << json.dump();
    const std::string uri = json["buffers"][0].value("uri", "data.bin");
    std::ofstream(dir / uri, std::ios::binary)
        .write(reinterpret_cast<const char *>(bin.data()), std::streamsize(bin.size()));
    return dir / (name + ".gltf");
  }

  // GLB container: 12-byte header, JSON chunk, BIN chunk (glTF 2.0 §4.4).
  std::vector<unsigned char> glb_bytes() const {
    nlohmann::json j = json;
    j["buffers"][0].erase("uri");
    std::string text = j.dump();
    while (text.size() % 4)
      text.push_back(' ');
    std::vector<unsigned char> b = bin;
    while (b.size() % 4)
      b.push_back(0);
    std::vector<unsigned char> out;
    auto u32 = [&](uint32_t v) {
      for (int i = 0; i < 4; ++i)
        out.push_back(static_cast<unsigned char>(v >> (8 * i)));
    };
    u32(0x46546C67); // 'glTF'
    u32(2);
    u32(uint32_t(12 + 8 + text.size() + 8 + b.size()));
    u32(uint32_t(text.size()));
    u32(0x4E4F534A);
    out.insert(out.end(), text.begin(), text.end());
    u32(uint32_t(b.size()));
    u32(0x004E4942);
    out.insert(out.end(), b.begin(), b.end());
    return out;
  }

  std::filesystem::path write_glb(const std::filesystem::path &dir, const std::string &name,
                                  size_t truncate_to = 0) const {
    std::filesystem::create_directories(dir);
    std::vector<unsigned char> b = glb_bytes();
    if (truncate_to) b.resize(std::min(truncate_to, b.size()));
    const auto path = dir / (name + ".glb");
    std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char *>(b.data()), std::streamsize(b.size()));
    return path;
  }
};

} // namespace dsr::test
