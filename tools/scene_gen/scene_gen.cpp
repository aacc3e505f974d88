#include "scene_gen/scene_gen.hpp"

#include <cmath>
#include <cstring>
#include <fstream>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <glm/glm.hpp>
#include <nlohmann/json.hpp>

namespace dsr::gen {
namespace {

constexpr float kPi = std::numbers::pi_v<float>;

// std::mt19937 is specified bit for bit; the standard distributions are not, so floats are made here.
struct Rng {
  std::mt19937 engine;
  explicit Rng(uint32_t seed) : engine(seed) {}
  float uniform() { return float(engine() >> 8) * (1.0f / 16777216.0f); }
  float uniform(float lo, float hi) { return lo + (hi - lo) * uniform(); }
};

struct Mesh {
  std::vector<glm::vec3> positions, normals;
  std::vector<glm::vec2> uvs;
  std::vector<uint32_t> indices;

  uint32_t vertex(glm::vec3 p, glm::vec3 n, glm::vec2 uv) {
    positions.push_back(p);
    normals.push_back(glm::normalize(n));
    uvs.push_back(uv);
    return uint32_t(positions.size() - 1);
  }
  void triangle(uint32_t a, uint32_t b, uint32_t c) { indices.insert(indices.end(), {a, b, c}); }

  // A grid of (nu x nv) quads over origin + s*u + t*v, s, t in [0, 1], facing cross(u, v).
  void quad(glm::vec3 origin, glm::vec3 u, glm::vec3 v, int nu = 1, int nv = 1) {
    const glm::vec3 n = glm::cross(u, v);
    const uint32_t base = uint32_t(positions.size());
    for (int j = 0; j <= nv; ++j)
      for (int i = 0; i <= nu; ++i) {
        const float s = float(i) / float(nu), t = float(j) / float(nv);
        vertex(origin + s * u + t * v, n, {s * glm::length(u), t * glm::length(v)});
      }
    for (int j = 0; j < nv; ++j)
      for (int i = 0; i < nu; ++i) {
        const uint32_t a = base + uint32_t(j * (nu + 1) + i), b = a + 1, c = a + uint32_t(nu + 1), d = c + 1;
        triangle(a, b, d);
        triangle(a, d, c);
      }
  }

  void box(glm::vec3 lo, glm::vec3 hi, int subdivisions = 1) {
    const glm::vec3 d = hi - lo;
    const int n = subdivisions;
    quad({lo.x, lo.y, hi.z}, {d.x, 0, 0}, {0, d.y, 0}, n, n);  // +Z
    quad({hi.x, lo.y, lo.z}, {-d.x, 0, 0}, {0, d.y, 0}, n, n); // -Z
    quad({hi.x, lo.y, hi.z}, {0, 0, -d.z}, {0, d.y, 0}, n, n); // +X
    quad({lo.x, lo.y, lo.z}, {0, 0, d.z}, {0, d.y, 0}, n, n);  // -X
    quad({lo.x, hi.y, hi.z}, {d.x, 0, 0}, {0, 0, -d.z}, n, n); // +Y
    quad({lo.x, lo.y, lo.z}, {d.x, 0, 0}, {0, 0, d.z}, n, n);  // -Y
  }

  // Outward-facing surface of revolution around +Y through `center`: radius(t) for t in [0, 1].
  template <typename Radius> void lathe(glm::vec3 center, float height, int segments, int rings, Radius radius) {
    const uint32_t base = uint32_t(positions.size());
    for (int j = 0; j <= rings; ++j) {
      const float t = float(j) / float(rings);
      const float r = radius(t);
      const float dr = (radius(std::min(1.0f, t + 1e-3f)) - radius(std::max(0.0f, t - 1e-3f))) /
                       ((std::min(1.0f, t + 1e-3f) - std::max(0.0f, t - 1e-3f)) * height);
      for (int i = 0; i <= segments; ++i) {
        const float a = 2.0f * kPi * float(i) / float(segments);
        const glm::vec3 dir(std::cos(a), 0.0f, -std::sin(a));
        vertex(center + dir * r + glm::vec3(0, t * height, 0), dir - glm::vec3(0, dr, 0), {float(i) / segments, t});
      }
    }
    for (int j = 0; j < rings; ++j)
      for (int i = 0; i < segments; ++i) {
        const uint32_t a = base + uint32_t(j * (segments + 1) + i), b = a + 1, c = a + uint32_t(segments + 1),
                       d = c + 1;
        triangle(a, b, d);
        triangle(a, d, c);
      }
  }

  void sphere(glm::vec3 center, float r, int segments, int rings) {
    const uint32_t base = uint32_t(positions.size());
    for (int j = 0; j <= rings; ++j) {
      const float phi = kPi * float(j) / float(rings);
      for (int i = 0; i <= segments; ++i) {
        const float a = 2.0f * kPi * float(i) / float(segments);
        const glm::vec3 n(std::sin(phi) * std::cos(a), -std::cos(phi), -std::sin(phi) * std::sin(a));
        vertex(center + r * n, n, {float(i) / segments, float(j) / rings});
      }
    }
    for (int j = 0; j < rings; ++j)
      for (int i = 0; i < segments; ++i) {
        const uint32_t a = base + uint32_t(j * (segments + 1) + i), b = a + 1, c = a + uint32_t(segments + 1),
                       d = c + 1;
        if (j != 0) triangle(a, b, d);
        if (j != rings - 1) triangle(a, d, c);
      }
  }

  // A semicircular arch (half annulus swept along +Z by `depth`) spanning x in [x0, x1] at height y.
  void arch(float x0, float x1, float y, float z, float thickness, float depth, int segments) {
    const float r_in = 0.5f * (x1 - x0), r_out = r_in + thickness;
    const glm::vec3 c(0.5f * (x0 + x1), y, z);
    for (int i = 0; i < segments; ++i) {
      const float a0 = kPi * float(i) / float(segments), a1 = kPi * float(i + 1) / float(segments);
      const glm::vec3 d0(std::cos(a0), std::sin(a0), 0), d1(std::cos(a1), std::sin(a1), 0);
      const glm::vec3 dz(0, 0, depth);
      quad(c + d1 * r_in, d0 * r_in - d1 * r_in, dz);    // soffit, facing down into the opening
      quad(c + d0 * r_out, d1 * r_out - d0 * r_out, dz); // extrados
      const glm::vec3 nf(0, 0, 1), nb(0, 0, -1);
      const uint32_t f0 = vertex(c + d0 * r_in + dz, nf, {}), f1 = vertex(c + d0 * r_out + dz, nf, {});
      const uint32_t f2 = vertex(c + d1 * r_out + dz, nf, {}), f3 = vertex(c + d1 * r_in + dz, nf, {});
      triangle(f0, f1, f2);
      triangle(f0, f2, f3);
      const uint32_t b0 = vertex(c + d0 * r_in, nb, {}), b1 = vertex(c + d0 * r_out, nb, {});
      const uint32_t b2 = vertex(c + d1 * r_out, nb, {}), b3 = vertex(c + d1 * r_in, nb, {});
      triangle(b0, b2, b1);
      triangle(b0, b3, b2);
    }
  }
};

struct Material {
  std::string name;
  glm::vec4 base_color{1.0f};
  float metallic = 0.0f, roughness = 0.5f;
  glm::vec3 emissive{0.0f};
  float emissive_strength = 1.0f;
};

// Collects meshes, materials and nodes and writes them as one .gltf and one .bin.
class GltfWriter {
public:
  int add_material(const Material &m) {
    nlohmann::ordered_json j;
    j["name"] = m.name;
    j["pbrMetallicRoughness"] = {{"baseColorFactor", {m.base_color.r, m.base_color.g, m.base_color.b, m.base_color.a}},
                                 {"metallicFactor", m.metallic},
                                 {"roughnessFactor", m.roughness}};
    if (m.emissive != glm::vec3(0.0f)) j["emissiveFactor"] = {m.emissive.r, m.emissive.g, m.emissive.b};
    if (m.emissive_strength != 1.0f) {
      j["extensions"]["KHR_materials_emissive_strength"]["emissiveStrength"] = m.emissive_strength;
      uses_emissive_strength_ = true;
    }
    materials_.push_back(j);
    return int(materials_.size()) - 1;
  }

  // Adds a mesh with one primitive and a node that places it; returns the node index.
  int add_mesh_node(const std::string &name, const Mesh &mesh, int material, glm::vec3 translation = glm::vec3(0)) {
    nlohmann::ordered_json prim;
    prim["attributes"] = {{"POSITION", accessor_vec3(mesh.positions, true)},
                          {"NORMAL", accessor_vec3(mesh.normals, false)},
                          {"TEXCOORD_0", accessor_vec2(mesh.uvs)}};
    prim["indices"] = accessor_indices(mesh.indices);
    prim["material"] = material;
    meshes_.push_back({{"name", name}, {"primitives", {prim}}});
    nlohmann::ordered_json node{{"name", name}, {"mesh", int(meshes_.size()) - 1}};
    if (translation != glm::vec3(0)) node["translation"] = {translation.x, translation.y, translation.z};
    nodes_.push_back(node);
    return int(nodes_.size()) - 1;
  }

  void add_camera_node(const std::string &name, glm::vec3 eye, glm::vec3 target, float yfov, float znear, float zfar) {
    cameras_.push_back(
        {{"name", name}, {"type", "perspective"}, {"perspective", {{"yfov", yfov}, {"znear", znear}, {"zfar", zfar}}}});
    // Rotation that turns the camera's -Z toward target (no roll): yaw about Y, then pitch about X.
    const glm::vec3 d = glm::normalize(target - eye);
    const float yaw = std::atan2(-d.x, -d.z), pitch = std::asin(d.y);
    const float cy = std::cos(0.5f * yaw), sy = std::sin(0.5f * yaw), cp = std::cos(0.5f * pitch),
                sp = std::sin(0.5f * pitch);
    // q = q_yaw * q_pitch, glTF order (x, y, z, w).
    nodes_.push_back({{"name", name},
                      {"camera", int(cameras_.size()) - 1},
                      {"translation", {eye.x, eye.y, eye.z}},
                      {"rotation", {cy * sp, sy * cp, -sy * sp, cy * cp}}});
  }

  void add_point_light_node(const std::string &name, glm::vec3 position, glm::vec3 color, float intensity) {
    lights_.push_back(
        {{"name", name}, {"type", "point"}, {"color", {color.r, color.g, color.b}}, {"intensity", intensity}});
    nodes_.push_back({{"name", name},
                      {"translation", {position.x, position.y, position.z}},
                      {"extensions", {{"KHR_lights_punctual", {{"light", int(lights_.size()) - 1}}}}}});
  }

  void write(const std::filesystem::path &gltf) {
    std::filesystem::path bin = gltf;
    bin.replace_extension(".bin");
    if (!gltf.parent_path().empty()) std::filesystem::create_directories(gltf.parent_path());
    nlohmann::ordered_json j;
    j["asset"] = {{"version", "2.0"}, {"generator", "dsr-gen (tools/scene_gen)"}};
    std::vector<std::string> used;
    if (!lights_.empty()) used.push_back("KHR_lights_punctual");
    if (uses_emissive_strength_) used.push_back("KHR_materials_emissive_strength");
    if (!used.empty()) j["extensionsUsed"] = used;
    j["scene"] = 0;
    std::vector<int> roots(nodes_.size());
    for (size_t i = 0; i < roots.size(); ++i)
      roots[i] = int(i);
    j["scenes"] = {{{"nodes", roots}}};
    j["nodes"] = nodes_;
    j["meshes"] = meshes_;
    j["materials"] = materials_;
    if (!cameras_.empty()) j["cameras"] = cameras_;
    if (!lights_.empty()) j["extensions"]["KHR_lights_punctual"]["lights"] = lights_;
    j["accessors"] = accessors_;
    j["bufferViews"] = views_;
    j["buffers"] = {{{"uri", bin.filename().string()}, {"byteLength", data_.size()}}};
    std::ofstream(gltf) << j.dump(1) << '\n';
    std::ofstream out(bin, std::ios::binary);
    out.write(reinterpret_cast<const char *>(data_.data()), std::streamsize(data_.size()));
    if (!out) throw std::runtime_error("cannot write " + bin.string());
  }

private:
  int view(const void *bytes, size_t size, int target) {
    while (data_.size() % 4)
      data_.push_back(0);
    const size_t offset = data_.size();
    data_.resize(offset + size);
    std::memcpy(data_.data() + offset, bytes, size);
    views_.push_back({{"buffer", 0}, {"byteOffset", offset}, {"byteLength", size}, {"target", target}});
    return int(views_.size()) - 1;
  }

  int accessor_vec3(const std::vector<glm::vec3> &v, bool bounds) {
    nlohmann::ordered_json a{{"bufferView", view(v.data(), v.size() * sizeof(glm::vec3), 34962)},
                             {"componentType", 5126},
                             {"count", v.size()},
                             {"type", "VEC3"}};
    if (bounds) {
      glm::vec3 lo(INFINITY), hi(-INFINITY);
      for (const auto &p : v)
        lo = glm::min(lo, p), hi = glm::max(hi, p);
      a["min"] = {lo.x, lo.y, lo.z};
      a["max"] = {hi.x, hi.y, hi.z};
    }
    accessors_.push_back(a);
    return int(accessors_.size()) - 1;
  }

  int accessor_vec2(const std::vector<glm::vec2> &v) {
    accessors_.push_back({{"bufferView", view(v.data(), v.size() * sizeof(glm::vec2), 34962)},
                          {"componentType", 5126},
                          {"count", v.size()},
                          {"type", "VEC2"}});
    return int(accessors_.size()) - 1;
  }

  int accessor_indices(const std::vector<uint32_t> &v) {
    accessors_.push_back({{"bufferView", view(v.data(), v.size() * sizeof(uint32_t), 34963)},
                          {"componentType", 5125},
                          {"count", v.size()},
                          {"type", "SCALAR"}});
    return int(accessors_.size()) - 1;
  }

  std::vector<unsigned char> data_;
  nlohmann::ordered_json accessors_ = nlohmann::ordered_json::array(), views_ = nlohmann::ordered_json::array();
  nlohmann::ordered_json meshes_ = nlohmann::ordered_json::array(), nodes_ = nlohmann::ordered_json::array();
  nlohmann::ordered_json materials_ = nlohmann::ordered_json::array(), cameras_ = nlohmann::ordered_json::array();
  nlohmann::ordered_json lights_ = nlohmann::ordered_json::array();
  bool uses_emissive_strength_ = false;
};

} // namespace

void write_room(const std::filesystem::path &gltf) {
  GltfWriter w;
  const int plaster = w.add_material({"plaster", {0.8f, 0.78f, 0.74f, 1}, 0.0f, 0.9f});
  const int floor_mat = w.add_material({"floor", {0.35f, 0.25f, 0.18f, 1}, 0.0f, 0.6f});
  const int red = w.add_material({"red plastic", {0.8f, 0.05f, 0.04f, 1}, 0.0f, 0.3f});
  const int gold = w.add_material({"gold", {1.0f, 0.766f, 0.336f, 1}, 1.0f, 0.25f});
  const int steel = w.add_material({"brushed steel", {0.56f, 0.57f, 0.58f, 1}, 1.0f, 0.6f});
  const int lamp = w.add_material({"lamp panel", {1, 1, 1, 1}, 0.0f, 1.0f, {1.0f, 0.9f, 0.75f}, 4.0f});
  Mesh floor, walls, ceiling;
  floor.quad({-3, 0, 3}, {6, 0, 0}, {0, 0, -6}, 4, 4);
  walls.quad({-3, 0, -3}, {6, 0, 0}, {0, 3, 0}, 4, 2); // back
  walls.quad({-3, 0, 3}, {0, 0, -6}, {0, 3, 0}, 4, 2); // left
  walls.quad({3, 0, -3}, {0, 0, 6}, {0, 3, 0}, 4, 2);  // right
  ceiling.quad({-3, 3, -3}, {6, 0, 0}, {0, 0, 6}, 4, 4);
  Mesh box, sphere, pillar, panel;
  box.box({-1.6f, 0, -1.2f}, {-0.6f, 1.0f, -0.2f});
  sphere.sphere({0.6f, 0.6f, -0.6f}, 0.6f, 48, 24);
  pillar.lathe({1.9f, 0, 0.8f}, 1.6f, 32, 8, [](float t) { return 0.35f - 0.12f * t; });
  panel.quad({-0.8f, 2.99f, -0.8f}, {1.6f, 0, 0}, {0, 0, 1.6f});
  w.add_mesh_node("floor", floor, floor_mat);
  w.add_mesh_node("walls", walls, plaster);
  w.add_mesh_node("ceiling", ceiling, plaster);
  w.add_mesh_node("red box", box, red);
  w.add_mesh_node("gold sphere", sphere, gold);
  w.add_mesh_node("steel pillar", pillar, steel);
  w.add_mesh_node("lamp panel", panel, lamp);
  w.add_point_light_node("ceiling light", {0, 2.6f, 0}, {1.0f, 0.95f, 0.85f}, 40.0f);
  w.add_camera_node("view", {0.0f, 1.6f, 5.5f}, {0.0f, 1.0f, -1.0f}, 0.9f, 0.05f, 50.0f);
  w.write(gltf);
}

void write_atrium(const std::filesystem::path &gltf, uint32_t seed, double size) {
  Rng rng(seed);
  GltfWriter w;
  const int stone = w.add_material({"stone", {0.7f, 0.66f, 0.58f, 1}, 0.0f, 0.8f});
  const int marble = w.add_material({"marble floor", {0.85f, 0.85f, 0.82f, 1}, 0.0f, 0.2f});
  const int bronze = w.add_material({"bronze", {0.8f, 0.5f, 0.3f, 1}, 1.0f, 0.35f});
  const int fabric = w.add_material({"banner", {0.5f, 0.08f, 0.1f, 1}, 0.0f, 0.95f});
  const float s = float(std::sqrt(std::max(size, 0.01)));
  const int seg = std::max(8, int(36 * s)), rings = std::max(4, int(12 * s));
  constexpr int kLevels = 3, kBaysX = 8, kBaysZ = 3;
  constexpr float kBay = 4.0f, kStorey = 6.0f, kCourtHalfZ = 6.0f;
  Mesh floors, columns, arches, walls, banners, ornaments;
  const float x_half = kBay * kBaysX * 0.5f;
  for (int level = 0; level <= kLevels; ++level) {
    const float y = float(level) * kStorey;
    const int n = std::max(2, int(32 * s));
    // Galleries on both sides of the open court; the ground floor covers the court too.
    for (int side = -1; side <= 1; side += 2) {
      const float z0 = side * kCourtHalfZ, z1 = side * (kCourtHalfZ + kBay * kBaysZ);
      floors.quad({-x_half, y, std::max(z0, z1)}, {2 * x_half, 0, 0}, {0, 0, -std::abs(z1 - z0)}, n, n / 2);
      if (level > 0)
        floors.quad({-x_half, y - 0.3f, std::min(z0, z1)}, {2 * x_half, 0, 0}, {0, 0, std::abs(z1 - z0)}, n, n / 2);
    }
    if (level == 0) floors.quad({-x_half, 0, kCourtHalfZ}, {2 * x_half, 0, 0}, {0, 0, -2 * kCourtHalfZ}, n, n);
    if (level == kLevels) continue;
    for (int side = -1; side <= 1; side += 2)
      for (int row = 0; row <= kBaysZ; ++row) {
        const float z = side * (kCourtHalfZ + kBay * float(row));
        for (int bay = 0; bay <= kBaysX; ++bay) {
          const float x = -x_half + kBay * float(bay);
          const float r = 0.45f + 0.05f * rng.uniform();
          columns.lathe({x, y, z}, kStorey - 2.2f, seg, rings, [r](float t) {
            return r * (1.0f - 0.12f * t) + 0.05f * std::sin(40.0f * t) * (t < 0.1f || t > 0.9f);
          });
          columns.box({x - 0.6f, y + kStorey - 2.2f, z - 0.6f}, {x + 0.6f, y + kStorey - 1.9f, z + 0.6f}, 2);
          if (bay < kBaysX) arches.arch(x + 0.6f, x + kBay - 0.6f, y + kStorey - 1.9f, z - 0.4f, 0.5f, 0.8f, seg);
        }
      }
    for (int side = -1; side <= 1; side += 2) {
      const float z = side * (kCourtHalfZ + kBay * kBaysZ + 0.5f);
      walls.quad({side < 0 ? -x_half : x_half, y, z}, {float(-side) * 2 * x_half, 0, 0}, {0, kStorey, 0},
                 std::max(2, int(24 * s)), std::max(2, int(6 * s)));
      for (int b = 0; b < kBaysX; ++b) {
        const float x = -x_half + kBay * (float(b) + 0.5f);
        const float sway = 0.3f * rng.uniform(-1.0f, 1.0f);
        banners.quad({x - 0.8f, y + 1.0f, z - side * 0.05f}, {1.6f, 0, 0}, {sway, kStorey - 3.5f, 0}, 6, 12);
        ornaments.sphere({x, y + kStorey - 0.8f, z - side * 0.6f}, 0.3f, seg / 2, rings / 2);
      }
    }
  }
  w.add_mesh_node("floors", floors, marble);
  w.add_mesh_node("columns", columns, stone);
  w.add_mesh_node("arches", arches, stone);
  w.add_mesh_node("walls", walls, stone);
  w.add_mesh_node("banners", banners, fabric);
  w.add_mesh_node("ornaments", ornaments, bronze);
  w.add_camera_node("nave", {-x_half + 1.5f, 1.7f, 0.0f}, {x_half, 4.0f, 1.5f}, 1.0f, 0.1f, 200.0f);
  w.write(gltf);
}

void write_triangle_sea(const std::filesystem::path &gltf, uint32_t seed, double size) {
  Rng rng(seed);
  GltfWriter w;
  const int mat = w.add_material({"sea", {0.1f, 0.3f, 0.5f, 1}, 0.0f, 0.4f});
  const int n = std::max(8, int(1024 * std::sqrt(std::max(size, 0.0001))));
  Mesh sea;
  const float cell = 0.05f;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const glm::vec3 c(float(i) * cell, 0.2f * std::sin(0.05f * float(i)) * std::cos(0.07f * float(j)),
                        float(j) * cell);
      const glm::vec3 a = c + glm::vec3(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)) * cell;
      const glm::vec3 b = c + glm::vec3(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)) * cell;
      const glm::vec3 d = c + glm::vec3(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)) * cell;
      glm::vec3 nrm = glm::cross(b - a, d - a);
      if (glm::length(nrm) == 0.0f) nrm = glm::vec3(0, 1, 0);
      const uint32_t ia = sea.vertex(a, nrm, {0, 0}), ib = sea.vertex(b, nrm, {1, 0}), id = sea.vertex(d, nrm, {0, 1});
      sea.triangle(ia, ib, id);
    }
  w.add_mesh_node("sea", sea, mat);
  const float extent = float(n) * cell;
  w.add_camera_node("overview", {extent * 0.5f, extent * 0.35f, extent * 1.2f}, {extent * 0.5f, 0, extent * 0.45f},
                    0.9f, 0.05f, extent * 4.0f);
  w.write(gltf);
}

} // namespace dsr::gen
