#include "dsr/load_gltf.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <string_view>

#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <tiny_gltf.h>

#include "dsr/error.hpp"
#include "dsr/shading.hpp"
#include "dsr/texture.hpp"
#include "limits/json_depth.hpp"
#include "scene/accessor.hpp"
#include "scene/file_access.hpp"
#include "scene/image_decode.hpp"
#include "scene/tangents.hpp"

namespace dsr {

const std::vector<std::string> &supported_extensions() {
  static const std::vector<std::string> list = {
      "KHR_lights_punctual",   "KHR_materials_emissive_strength", "KHR_materials_unlit",
      "KHR_texture_transform", "KHR_mesh_quantization",
  };
  return list;
}

namespace {

// tinygltf image callback: keeps the encoded bytes; the loader decodes (with OpenImageIO, the
// one decoder dsr uses) only the images that a material uses, once per color space.
bool keep_encoded_image(tinygltf::Image *image, const int, std::string *, std::string *, int, int,
                        const unsigned char *bytes, int size, void *) {
  image->image.assign(bytes, bytes + std::max(size, 0));
  image->width = image->height = 0;
  return true;
}

std::string one_line(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == ' '))
    s.pop_back();
  std::replace(s.begin(), s.end(), '\n', ';');
  return s;
}

// The JSON text of a .gltf, or the JSON chunk of a .glb (12-byte header, then the chunk's length and
// type); empty when a .glb is too short to hold one (tinygltf then says what is wrong).
std::string_view json_text(const std::string &bytes, bool glb) {
  if (!glb) return bytes;
  if (bytes.size() < 20) return {};
  uint32_t length = 0;
  std::memcpy(&length, bytes.data() + 12, 4);
  return std::string_view(bytes).substr(20, std::min<size_t>(length, bytes.size() - 20));
}

tinygltf::Model read_model(const std::filesystem::path &file, const LoadOptions &options) {
  const std::string name = file.string();
  std::error_code ec;
  if (!std::filesystem::exists(file, ec)) throw Error(name, "file not found");
  if (!std::filesystem::is_regular_file(file, ec)) throw Error(name, "is not a regular file");
  const uint64_t size = std::filesystem::file_size(file, ec);
  if (size > options.limits.max_memory)
    throw Error(name, "holds " + format_bytes(size) + ", more than limits.max_memory " +
                          format_bytes(options.limits.max_memory) + ": not read");
  FileAccess access;
  access.base = std::filesystem::canonical(file, ec).parent_path();
  access.root = options.asset_root ? std::filesystem::canonical(*options.asset_root, ec) : access.base;
  if (ec) throw Error(options.asset_root ? options.asset_root->string() : name, "cannot be resolved: " + ec.message());
  access.allow_outside = options.allow_outside_files;
  access.budget = options.limits.max_memory - size;
  std::ifstream in(file, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), {});
  if (!in.eof() && in.fail()) throw Error(name, "cannot be read");
  const bool glb = bytes.size() >= 4 && std::string_view(bytes.data(), 4) == "glTF";
  check_json_depth(json_text(bytes, glb), name); // before tinygltf's recursive parser sees it
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(&keep_encoded_image, nullptr);
  loader.SetFsCallbacks(file_callbacks(access));
  tinygltf::Model model;
  std::string err, warn;
  const std::string base_dir = access.base.string();
  const bool ok =
      glb ? loader.LoadBinaryFromMemory(&model, &err, &warn, reinterpret_cast<const unsigned char *>(bytes.data()),
                                        unsigned(bytes.size()), base_dir)
          : loader.LoadASCIIFromString(&model, &err, &warn, bytes.data(), unsigned(bytes.size()), base_dir);
  // A refused file is an error even where tinygltf would go on without it (an unused image).
  if (!access.refused.empty()) throw Error(name, access.refused);
  if (!ok) throw Error(name, err.empty() ? "not a valid glTF file" : one_line(err));
  return model;
}

glm::mat4 node_local_matrix(const tinygltf::Node &node, const std::string &where) {
  if (node.matrix.size() == 16) {
    glm::mat4 m;
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r)
        m[c][r] = float(node.matrix[size_t(c * 4 + r)]);
    return m;
  }
  if (!node.matrix.empty()) throw Error(where, "matrix must have 16 elements");
  glm::mat4 m(1.0f);
  if (node.translation.size() == 3)
    m = glm::translate(m, glm::vec3(node.translation[0], node.translation[1], node.translation[2]));
  if (node.rotation.size() == 4) {
    const glm::quat q(float(node.rotation[3]), float(node.rotation[0]), float(node.rotation[1]),
                      float(node.rotation[2]));
    m = m * glm::mat4_cast(glm::normalize(q));
  }
  if (node.scale.size() == 3) m = glm::scale(m, glm::vec3(node.scale[0], node.scale[1], node.scale[2]));
  return m;
}

double number_or(const tinygltf::Value &obj, const char *key, double fallback) {
  if (!obj.IsObject() || !obj.Has(key)) return fallback;
  const auto &v = obj.Get(key);
  return v.IsNumber() ? v.GetNumberAsDouble() : fallback;
}

class Loader {
public:
  Loader(const tinygltf::Model &model, std::string file, MemoryBudget &budget)
      : model_(model), file_(std::move(file)), budget_(budget) {}

  Scene load(const LoadOptions &options) {
    scene_.file = file_;
    scene_.extensions_used = model_.extensionsUsed;
    scene_.extensions_required = model_.extensionsRequired;
    for (const std::string &ext : model_.extensionsRequired)
      if (std::find(supported_extensions().begin(), supported_extensions().end(), ext) == supported_extensions().end())
        throw Error(file_, "extensionsRequired lists '" + ext + "', which dsr does not support");
    scene_.scene_count = int(model_.scenes.size());
    scene_.image_count = int(model_.images.size());
    scene_.texture_count = int(model_.textures.size());
    load_samplers();
    load_materials(options.features);
    traverse(options);
    for (const Instance &inst : scene_.instances)
      scene_.bounds.extend(inst.world_bounds);
    return std::move(scene_);
  }

private:
  std::string at(const char *array, size_t index) const {
    return file_ + ": " + array + "[" + std::to_string(index) + "]";
  }

  void load_samplers() {
    for (size_t i = 0; i < model_.samplers.size(); ++i) {
      const auto &s = model_.samplers[i];
      Sampler out;
      auto filter = [&](int v, Filter fallback, bool min) {
        if (v < 0) return fallback;
        const bool valid = v == 9728 || v == 9729 || (min && v >= 9984 && v <= 9987);
        if (!valid) throw Error(at("samplers", i), "filter " + std::to_string(v) + " is not a glTF filter");
        return Filter(v);
      };
      auto wrap = [&](int v) {
        if (v != 10497 && v != 33071 && v != 33648)
          throw Error(at("samplers", i), "wrap mode " + std::to_string(v) + " is not a glTF wrap mode");
        return Wrap(v);
      };
      out.mag = filter(s.magFilter, Filter::Linear, false);
      out.min = filter(s.minFilter, Filter::LinearMipmapLinear, true);
      out.wrap_s = wrap(s.wrapS);
      out.wrap_t = wrap(s.wrapT);
      scene_.samplers.push_back(out);
    }
  }

  TextureRef texture_ref(int texture, int texcoord, const tinygltf::ExtensionMap &ext, bool srgb,
                         const std::string &where) {
    TextureRef ref;
    if (texture < 0) return ref;
    if (size_t(texture) >= model_.textures.size())
      throw Error(where, "texture " + std::to_string(texture) + " does not exist");
    const auto &tex = model_.textures[size_t(texture)];
    if (tex.source < 0 || size_t(tex.source) >= model_.images.size())
      throw Error(where, "textures[" + std::to_string(texture) + "] has no valid image source");
    if (tex.sampler >= 0 && size_t(tex.sampler) >= model_.samplers.size())
      throw Error(where, "textures[" + std::to_string(texture) + "] sampler does not exist");
    if (texcoord < 0 || texcoord > 1) throw Error(where, "texCoord " + std::to_string(texcoord) + " is not 0 or 1");
    ref.sampler = tex.sampler;
    ref.texcoord = texcoord;
    ref.mip_chain = mip_chain(tex.source, srgb);
    if (auto it = ext.find("KHR_texture_transform"); it != ext.end()) {
      const auto &t = it->second;
      glm::vec2 offset(0.0f), scale(1.0f);
      if (t.Has("offset") && t.Get("offset").ArrayLen() == 2)
        offset = glm::vec2(t.Get("offset").Get(0).GetNumberAsDouble(), t.Get("offset").Get(1).GetNumberAsDouble());
      if (t.Has("scale") && t.Get("scale").ArrayLen() == 2)
        scale = glm::vec2(t.Get("scale").Get(0).GetNumberAsDouble(), t.Get("scale").Get(1).GetNumberAsDouble());
      const float rotation = float(number_or(t, "rotation", 0.0));
      // KHR_texture_transform: T * R * S, with R = [[cos, sin], [-sin, cos]] (column-major: rows as written).
      const float c = std::cos(rotation), s = std::sin(rotation);
      const glm::mat2 r(c, -s, s, c);
      ref.transform.linear = r * glm::mat2(scale.x, 0.0f, 0.0f, scale.y);
      ref.transform.offset = offset;
      ref.transform.identity = false;
      if (t.Has("texCoord")) ref.texcoord = int(number_or(t, "texCoord", texcoord));
      if (ref.texcoord < 0 || ref.texcoord > 1)
        throw Error(where, "KHR_texture_transform texCoord " + std::to_string(ref.texcoord) + " is not 0 or 1");
    }
    return ref;
  }

  int mip_chain(int image, bool srgb) {
    const auto key = std::make_pair(image, srgb);
    if (auto it = chain_of_.find(key); it != chain_of_.end()) return it->second;
    const auto &img = model_.images[size_t(image)];
    // tinygltf goes on without an image file it cannot find (a warning): a material uses it here.
    if (img.image.empty() && !img.uri.empty() && img.uri.rfind("data:", 0) != 0)
      throw Error(at("images", size_t(image)), "the URI '" + img.uri + "' names no file in the scene's folder");
    DecodedImage decoded = decode_image(img.image.data(), img.image.size(), at("images", size_t(image)), budget_);
    MipChain chain = build_mip_chain(decoded.width, decoded.height, std::move(decoded.texels), srgb, decoded.eight_bit);
    chain.image = image;
    scene_.mip_chains.push_back(std::move(chain));
    const int index = int(scene_.mip_chains.size()) - 1;
    chain_of_[key] = index;
    return index;
  }

  void load_materials(const MaterialFeatures &features) {
    for (size_t i = 0; i < model_.materials.size(); ++i) {
      const auto &m = model_.materials[i];
      const std::string where = at("materials", i);
      Material out;
      out.name = m.name;
      const auto &pbr = m.pbrMetallicRoughness;
      if (pbr.baseColorFactor.size() == 4)
        out.base_color_factor =
            glm::vec4(pbr.baseColorFactor[0], pbr.baseColorFactor[1], pbr.baseColorFactor[2], pbr.baseColorFactor[3]);
      out.metallic_factor = float(pbr.metallicFactor);
      out.roughness_factor = float(pbr.roughnessFactor);
      if (m.emissiveFactor.size() == 3)
        out.emissive_factor = glm::vec3(m.emissiveFactor[0], m.emissiveFactor[1], m.emissiveFactor[2]);
      if (auto it = m.extensions.find("KHR_materials_emissive_strength"); it != m.extensions.end())
        out.emissive_factor *= float(number_or(it->second, "emissiveStrength", 1.0));
      out.unlit = m.extensions.count("KHR_materials_unlit") > 0;
      out.double_sided = m.doubleSided;
      out.alpha_cutoff = float(m.alphaCutoff);
      if (m.alphaMode == "MASK")
        out.alpha_mode = AlphaMode::Mask;
      else if (m.alphaMode == "BLEND")
        out.alpha_mode = features.blend ? AlphaMode::Blend : AlphaMode::Opaque;
      else if (m.alphaMode != "OPAQUE" && !m.alphaMode.empty())
        throw Error(where, "alphaMode '" + m.alphaMode + "' is not OPAQUE, MASK or BLEND");
      out.base_color = texture_ref(pbr.baseColorTexture.index, pbr.baseColorTexture.texCoord,
                                   pbr.baseColorTexture.extensions, true, where + " baseColorTexture");
      out.metallic_roughness =
          texture_ref(pbr.metallicRoughnessTexture.index, pbr.metallicRoughnessTexture.texCoord,
                      pbr.metallicRoughnessTexture.extensions, false, where + " metallicRoughnessTexture");
      if (features.normal_maps)
        out.normal = texture_ref(m.normalTexture.index, m.normalTexture.texCoord, m.normalTexture.extensions, false,
                                 where + " normalTexture");
      out.normal_scale = float(m.normalTexture.scale);
      if (features.occlusion_maps)
        out.occlusion = texture_ref(m.occlusionTexture.index, m.occlusionTexture.texCoord,
                                    m.occlusionTexture.extensions, false, where + " occlusionTexture");
      out.occlusion_strength = float(m.occlusionTexture.strength);
      if (features.emission)
        out.emissive = texture_ref(m.emissiveTexture.index, m.emissiveTexture.texCoord, m.emissiveTexture.extensions,
                                   true, where + " emissiveTexture");
      else
        out.emissive_factor = glm::vec3(0.0f);
      scene_.materials.push_back(std::move(out));
    }
  }

  // Loads mesh `mesh_index`'s triangle primitives once; instances share them.
  const std::vector<int> &mesh_primitives(int mesh_index) {
    if (auto it = primitives_of_mesh_.find(mesh_index); it != primitives_of_mesh_.end()) return it->second;
    const auto &mesh = model_.meshes[size_t(mesh_index)];
    std::vector<int> list;
    for (size_t p = 0; p < mesh.primitives.size(); ++p) {
      const std::string where = at("meshes", size_t(mesh_index)) + ".primitives[" + std::to_string(p) + "]";
      std::optional<Primitive> prim = load_primitive(mesh.primitives[p], where);
      if (!prim) continue;
      scene_.primitives.push_back(std::move(*prim));
      list.push_back(int(scene_.primitives.size()) - 1);
    }
    return primitives_of_mesh_[mesh_index] = std::move(list);
  }

  std::optional<Primitive> load_primitive(const tinygltf::Primitive &p, const std::string &where) {
    const int mode = p.mode < 0 ? TINYGLTF_MODE_TRIANGLES : p.mode;
    if (mode == TINYGLTF_MODE_POINTS) {
      ++scene_.counters.point_primitives_skipped;
      return std::nullopt;
    }
    if (mode == TINYGLTF_MODE_LINE || mode == TINYGLTF_MODE_LINE_LOOP || mode == TINYGLTF_MODE_LINE_STRIP) {
      ++scene_.counters.line_primitives_skipped;
      return std::nullopt;
    }
    if (mode != TINYGLTF_MODE_TRIANGLES && mode != TINYGLTF_MODE_TRIANGLE_STRIP && mode != TINYGLTF_MODE_TRIANGLE_FAN)
      throw Error(where, "mode " + std::to_string(mode) + " is not a glTF primitive mode");
    auto attribute = [&](const char *name) {
      auto it = p.attributes.find(name);
      return it == p.attributes.end() ? -1 : it->second;
    };
    const int position = attribute("POSITION");
    if (position < 0) throw Error(where, "has no POSITION attribute");
    Primitive out;
    out.positions = narrowed<glm::vec3>(read_float_accessor(model_, position, {3}, where + " POSITION", budget_));
    const size_t vertex_count = out.positions.size();
    auto read_attribute = [&](const char *name, std::initializer_list<int> components) {
      std::vector<glm::vec4> values;
      if (int a = attribute(name); a >= 0) {
        values = read_float_accessor(model_, a, components, where + " " + name, budget_);
        if (values.size() != vertex_count)
          throw Error(where, std::string(name) + " has " + std::to_string(values.size()) + " elements, POSITION has " +
                                 std::to_string(vertex_count));
      }
      return values;
    };
    out.normals = narrowed<glm::vec3>(read_attribute("NORMAL", {3}));
    out.tangents = read_attribute("TANGENT", {4});
    for (int set = 0; set < 2; ++set)
      out.texcoords[size_t(set)] = narrowed<glm::vec2>(read_attribute(set == 0 ? "TEXCOORD_0" : "TEXCOORD_1", {2}));
    out.colors = read_attribute("COLOR_0", {3, 4});

    std::vector<uint32_t> vertices;
    if (p.indices >= 0) {
      vertices = read_index_accessor(model_, p.indices, where + " indices", budget_);
      for (size_t i = 0; i < vertices.size(); ++i)
        if (vertices[i] >= vertex_count)
          throw Error(where + " (accessors[" + std::to_string(p.indices) + "])",
                      "index " + std::to_string(vertices[i]) + " at position " + std::to_string(i) +
                          " is out of range (" + std::to_string(vertex_count) + " vertices)");
    } else {
      if (vertex_count > 0xFFFFFFFFull) throw Error(where, "more than 2^32 vertices");
      vertices.resize(vertex_count);
      for (size_t i = 0; i < vertex_count; ++i)
        vertices[i] = uint32_t(i);
    }
    if (mode != TINYGLTF_MODE_TRIANGLES && vertices.size() > 2)
      budget_.charge(uint64_t(vertices.size() - 2) * 3 * sizeof(uint32_t), where, "the strip or fan's triangle list");
    out.indices = triangle_list(std::move(vertices), mode);
    drop_nonfinite_triangles(out);
    if (p.material >= 0 && size_t(p.material) >= scene_.materials.size())
      throw Error(where, "material " + std::to_string(p.material) + " does not exist");
    out.material = p.material;
    if (p.material < 0) ++scene_.counters.primitives_without_material;
    if (out.material >= 0 && scene_.materials[size_t(out.material)].normal.present() && out.tangents.empty()) {
      const int set = scene_.materials[size_t(out.material)].normal.texcoord;
      if (out.normals.empty() || out.texcoords[size_t(set)].empty()) {
        ++scene_.counters.normal_maps_without_tangents; // nothing to build tangents from
      } else {
        TangentCounters tc;
        generate_tangents(out, set, tc);
        ++scene_.counters.tangents_generated;
        scene_.counters.tangent_vertices_split += tc.vertices_split;
      }
    }
    for (const glm::vec3 &v : out.positions)
      if (std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z)) out.bounds.extend(v);
    return out;
  }

  // An accessor's four-component values as vec2 or vec3, in one allocation.
  template <typename Vec> static std::vector<Vec> narrowed(const std::vector<glm::vec4> &values) {
    std::vector<Vec> out;
    out.reserve(values.size());
    for (const glm::vec4 &v : values)
      out.emplace_back(v);
    return out;
  }

  // glTF 2.0 §3.7.2.1: strips p_i = {v_i, v_{i+(1+i%2)}, v_{i+(2-i%2)}}, fans p_i = {v_{i+1}, v_{i+2}, v_0}.
  static std::vector<uint32_t> triangle_list(std::vector<uint32_t> v, int mode) {
    if (mode == TINYGLTF_MODE_TRIANGLES) {
      v.resize(v.size() / 3 * 3);
      return v;
    }
    std::vector<uint32_t> out;
    if (v.size() < 3) return out;
    out.reserve((v.size() - 2) * 3);
    for (size_t i = 0; i + 2 < v.size(); ++i) {
      if (mode == TINYGLTF_MODE_TRIANGLE_STRIP)
        out.insert(out.end(), {v[i], v[i + 1 + i % 2], v[i + 2 - i % 2]});
      else
        out.insert(out.end(), {v[i + 1], v[i + 2], v[0]});
    }
    return out;
  }

  // A triangle with a NaN or infinite vertex position cannot be rasterized meaningfully: drop it
  // and count it (docs/design.md §9). The primitive's triangle ids then skip nothing: dropped triangles
  // are replaced by degenerate ones so that id.prim keeps indexing the file's triangle list.
  void drop_nonfinite_triangles(Primitive &prim) {
    auto finite = [&](uint32_t i) {
      const glm::vec3 &p = prim.positions[i];
      return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z);
    };
    std::optional<uint32_t> any_finite;
    for (uint32_t i = 0; i < prim.positions.size() && !any_finite; ++i)
      if (finite(i)) any_finite = i;
    for (size_t t = 0; t + 2 < prim.indices.size(); t += 3) {
      uint32_t *tri = &prim.indices[t];
      if (finite(tri[0]) && finite(tri[1]) && finite(tri[2])) continue;
      ++scene_.counters.nonfinite_triangles_dropped;
      const uint32_t keep = any_finite.value_or(0);
      tri[0] = tri[1] = tri[2] = keep;
    }
    if (!any_finite) prim.indices.clear();
  }

  void traverse(const LoadOptions &options) {
    int scene_index = options.scene.value_or(model_.defaultScene >= 0 ? model_.defaultScene : 0);
    std::vector<int> roots;
    if (model_.scenes.empty()) {
      if (options.scene)
        throw Error(file_, "options.scene " + std::to_string(*options.scene) + ": the file has no scenes");
      scene_index = -1;
    } else {
      if (scene_index < 0 || size_t(scene_index) >= model_.scenes.size())
        throw Error(file_, "scene " + std::to_string(scene_index) + " does not exist (the file has " +
                               std::to_string(model_.scenes.size()) + ")");
      roots = model_.scenes[size_t(scene_index)].nodes;
    }
    scene_.scene_index = scene_index;
    std::vector<bool> visited(model_.nodes.size(), false);
    // Pre-order, children in array order (the order id.inst counts), on an explicit stack: a chain
    // of nodes as deep as a file can nest them cannot overflow the call stack.
    std::vector<std::pair<int, glm::mat4>> stack;
    for (auto root = roots.rbegin(); root != roots.rend(); ++root)
      stack.emplace_back(*root, glm::mat4(1.0f));
    while (!stack.empty()) {
      const auto [node_index, parent] = stack.back();
      stack.pop_back();
      const glm::mat4 world = visit(node_index, parent, visited);
      const std::vector<int> &children = model_.nodes[size_t(node_index)].children;
      for (auto child = children.rbegin(); child != children.rend(); ++child)
        stack.emplace_back(*child, world);
    }
  }

  // One node: its instances, camera and light; returns its world matrix for its children.
  glm::mat4 visit(int node_index, const glm::mat4 &parent, std::vector<bool> &visited) {
    if (node_index < 0 || size_t(node_index) >= model_.nodes.size())
      throw Error(file_, "node " + std::to_string(node_index) + " does not exist");
    const std::string where = at("nodes", size_t(node_index));
    if (visited[size_t(node_index)]) throw Error(where, "is reached twice: the node hierarchy is not a forest");
    visited[size_t(node_index)] = true;
    const auto &node = model_.nodes[size_t(node_index)];
    const glm::mat4 world = parent * node_local_matrix(node, where);
    if (node.mesh >= 0) {
      if (size_t(node.mesh) >= model_.meshes.size())
        throw Error(where, "mesh " + std::to_string(node.mesh) + " does not exist");
      for (int prim : mesh_primitives(node.mesh)) {
        const Primitive &p = scene_.primitives[size_t(prim)];
        budget_.charge(p.indices.size() / 3 * kBytesPerInstancedTriangle, where,
                       "an instance of " + std::to_string(p.indices.size() / 3) + " triangles");
        scene_.instances.push_back(make_instance(world, prim, node_index, p.bounds));
      }
    }
    if (node.camera >= 0) add_camera(node, node.camera, world, where);
    if (auto it = node.extensions.find("KHR_lights_punctual"); it != node.extensions.end())
      add_light(int(number_or(it->second, "light", -1)), world, where);
    return world;
  }

  void add_camera(const tinygltf::Node &node, int index, const glm::mat4 &world, const std::string &where) {
    if (size_t(index) >= model_.cameras.size())
      throw Error(where, "camera " + std::to_string(index) + " does not exist");
    const auto &c = model_.cameras[size_t(index)];
    SceneCamera out;
    out.name = c.name.empty() ? "camera " + std::to_string(index) : c.name;
    out.node_name = node.name;
    // glTF cameras must not be scaled; the rigid part of the node transform is what places them.
    glm::mat4 rigid(1.0f);
    rigid[2] = glm::vec4(glm::normalize(glm::vec3(world[2])), 0.0f);
    rigid[0] = glm::vec4(glm::normalize(glm::cross(glm::vec3(world[1]), glm::vec3(rigid[2]))), 0.0f);
    rigid[1] = glm::vec4(glm::cross(glm::vec3(rigid[2]), glm::vec3(rigid[0])), 0.0f);
    rigid[3] = world[3];
    out.camera_to_world = rigid;
    if (c.type == "orthographic") {
      out.type = ProjectionType::Orthographic;
      out.xmag = float(c.orthographic.xmag);
      out.ymag = float(c.orthographic.ymag);
      out.znear = float(c.orthographic.znear);
      out.zfar = float(c.orthographic.zfar);
      if (!(out.xmag != 0.0f && out.ymag != 0.0f && *out.zfar > out.znear && out.znear >= 0.0f))
        throw Error(at("cameras", size_t(index)), "orthographic xmag, ymag, znear, zfar are not valid");
    } else {
      out.type = ProjectionType::Perspective;
      out.yfov = float(c.perspective.yfov);
      out.znear = float(c.perspective.znear);
      if (c.perspective.aspectRatio > 0.0) out.aspect_ratio = float(c.perspective.aspectRatio);
      if (c.perspective.zfar > 0.0) out.zfar = float(c.perspective.zfar);
      if (!(out.yfov > 0.0f && out.yfov < kPi<float> && out.znear > 0.0f && (!out.zfar || *out.zfar > out.znear)))
        throw Error(at("cameras", size_t(index)), "perspective yfov, znear, zfar are not valid");
    }
    scene_.cameras.push_back(out);
  }

  void add_light(int index, const glm::mat4 &world, const std::string &where) {
    if (index < 0 || size_t(index) >= model_.lights.size())
      throw Error(where, "KHR_lights_punctual light " + std::to_string(index) + " does not exist");
    const auto &l = model_.lights[size_t(index)];
    Light out;
    out.name = l.name;
    if (l.type == "directional")
      out.type = LightType::Directional;
    else if (l.type == "spot")
      out.type = LightType::Spot;
    else if (l.type == "point")
      out.type = LightType::Point;
    else
      throw Error(at("KHR_lights_punctual.lights", size_t(index)), "type '" + l.type + "' is not valid");
    if (l.color.size() == 3) out.color = glm::vec3(l.color[0], l.color[1], l.color[2]);
    out.intensity = float(l.intensity);
    if (l.range > 0.0) out.range = float(l.range);
    out.inner_cone_angle = float(l.spot.innerConeAngle);
    out.outer_cone_angle = float(l.spot.outerConeAngle);
    out.position = glm::vec3(world[3]);
    out.direction = glm::normalize(glm::vec3(world * glm::vec4(0.0f, 0.0f, -1.0f, 0.0f)));
    scene_.lights.push_back(out);
  }

  const tinygltf::Model &model_;
  std::string file_;
  MemoryBudget &budget_;
  Scene scene_;
  std::map<std::pair<int, bool>, int> chain_of_;
  std::map<int, std::vector<int>> primitives_of_mesh_;
};

} // namespace

// The bytes of the scene's files: the .gltf/.glb and the external buffers and images it read.
uint64_t input_bytes(const std::filesystem::path &file, const tinygltf::Model &model) {
  uint64_t bytes = std::filesystem::file_size(file);
  auto external = [](const std::string &uri) { return !uri.empty() && uri.rfind("data:", 0) != 0; };
  for (const auto &b : model.buffers)
    if (external(b.uri)) bytes += b.data.size();
  for (const auto &i : model.images)
    if (external(i.uri)) bytes += i.image.size();
  return bytes;
}

std::vector<std::string> ignored_extensions(const Scene &scene) {
  std::vector<std::string> out;
  for (const std::string &ext : scene.extensions_used)
    if (std::find(supported_extensions().begin(), supported_extensions().end(), ext) == supported_extensions().end())
      out.push_back(ext);
  return out;
}

Scene load_gltf(const std::filesystem::path &file, const LoadOptions &options) {
  const tinygltf::Model model = read_model(file, options);
  const MemoryLimits &limits = options.limits;
  const uint64_t input = input_bytes(file, model);
  const uint64_t by_expansion = input > (UINT64_MAX - kExpansionAllowance) / std::max<uint64_t>(limits.max_expansion, 1)
                                    ? UINT64_MAX
                                    : input * limits.max_expansion + kExpansionAllowance;
  MemoryBudget budget =
      by_expansion < limits.max_memory
          ? MemoryBudget(by_expansion, "limits.max_expansion " + std::to_string(limits.max_expansion) + " x the " +
                                           format_bytes(input) + " of the scene's files + " +
                                           format_bytes(kExpansionAllowance))
          : MemoryBudget(limits.max_memory, "limits.max_memory " + format_bytes(limits.max_memory));
  return Loader(model, file.string(), budget).load(options);
}

} // namespace dsr
