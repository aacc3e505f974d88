// The scene as plain data, independent of the file format it came from (docs/design.md §1).
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "dsr/counters.hpp"

namespace dsr {

struct Bounds {
  glm::vec3 min{std::numeric_limits<float>::infinity()};
  glm::vec3 max{-std::numeric_limits<float>::infinity()};
  bool empty() const { return !(min.x <= max.x && min.y <= max.y && min.z <= max.z); }
  void extend(const glm::vec3 &p) {
    min = glm::min(min, p);
    max = glm::max(max, p);
  }
  void extend(const Bounds &b) {
    if (!b.empty()) {
      extend(b.min);
      extend(b.max);
    }
  }
};

Bounds transform_bounds(const Bounds &b, const glm::mat4 &m);

// glTF sampler state (numeric values are the glTF / OpenGL enums).
enum class Wrap : uint16_t { Repeat = 10497, ClampToEdge = 33071, MirroredRepeat = 33648 };
enum class Filter : uint16_t {
  Nearest = 9728,
  Linear = 9729,
  NearestMipmapNearest = 9984,
  LinearMipmapNearest = 9985,
  NearestMipmapLinear = 9986,
  LinearMipmapLinear = 9987,
};

struct Sampler {
  Filter mag = Filter::Linear;             // glTF leaves an absent filter to the renderer: dsr
  Filter min = Filter::LinearMipmapLinear; // documents trilinear as its choice.
  Wrap wrap_s = Wrap::Repeat;
  Wrap wrap_t = Wrap::Repeat;
};

// One level of a mip chain: linear RGBA float texels, row 0 at the image's top (glTF UV (0,0)).
struct MipLevel {
  int width = 0, height = 0;
  std::vector<glm::vec4> texels;
};

// A decoded image in one color space, with its full mip chain (2x2 box filter in linear space).
struct MipChain {
  int image = -1;
  bool srgb = false;
  std::vector<MipLevel> levels;
};

// KHR_texture_transform: uv' = T * R * S * uv.
struct UvTransform {
  glm::mat2 linear{1.0f};
  glm::vec2 offset{0.0f};
  bool identity = true;
};

struct TextureRef {
  int mip_chain = -1; // index into Scene::mip_chains; -1 = no texture
  int sampler = -1;   // index into Scene::samplers; -1 = default sampler
  int texcoord = 0;   // TEXCOORD_n set
  UvTransform transform;
  bool present() const { return mip_chain >= 0; }
};

enum class AlphaMode : uint8_t { Opaque, Mask, Blend };

struct Material {
  std::string name;
  glm::vec4 base_color_factor{1.0f};
  float metallic_factor = 1.0f;
  float roughness_factor = 1.0f;
  glm::vec3 emissive_factor{0.0f}; // already multiplied by KHR_materials_emissive_strength
  float normal_scale = 1.0f;
  float occlusion_strength = 1.0f;
  float alpha_cutoff = 0.5f;
  AlphaMode alpha_mode = AlphaMode::Opaque;
  bool double_sided = false;
  bool unlit = false; // KHR_materials_unlit
  TextureRef base_color, metallic_roughness, normal, occlusion, emissive;

  bool emits() const { return emissive_factor != glm::vec3(0.0f); }
  bool textured() const {
    return base_color.present() || metallic_roughness.present() || normal.present() || occlusion.present() ||
           emissive.present();
  }
};

// A triangle primitive in its mesh's local space. Strips and fans are converted to lists
// (glTF 2.0 §3.7.2.1 order); non-indexed primitives get the identity index list.
struct Primitive {
  std::vector<glm::vec3> positions;
  std::vector<glm::vec3> normals;                  // empty: flat normals from the geometric normal
  std::vector<glm::vec4> tangents;                 // empty: no TANGENT attribute
  std::array<std::vector<glm::vec2>, 2> texcoords; // TEXCOORD_0, TEXCOORD_1; empty when absent
  std::vector<glm::vec4> colors;                   // COLOR_0 (RGB gets alpha 1); empty when absent
  std::vector<uint32_t> indices;                   // 3 per triangle
  int material = -1;                               // -1: the glTF default material
  Bounds bounds;
  uint32_t triangle_count() const { return static_cast<uint32_t>(indices.size() / 3); }
};

// A (node, triangle primitive) pair of the traversal: the unit the `id.inst` channel counts.
struct Instance {
  glm::mat4 world{1.0f};
  glm::mat3 normal_matrix{1.0f}; // inverse transpose of world's upper 3x3
  int primitive = -1;            // index into Scene::primitives
  int node = -1;
  bool flips_winding = false; // negative determinant (glTF: reverses front faces)
  Bounds world_bounds;
};

// The instance of `primitive` (with local bounds `bounds`) placed by world matrix `world`:
// normal matrix = sign(det) * cofactor(world's 3x3), i.e. |det| times the inverse transpose, which
// stays finite for singular matrices and keeps normals on the front side under mirroring.
Instance make_instance(const glm::mat4 &world, int primitive, int node, const Bounds &bounds);

enum class LightType : uint8_t { Directional, Point, Spot };

// KHR_lights_punctual in world space (placed by its node; it shines down the node's -Z).
struct Light {
  std::string name;
  LightType type = LightType::Point;
  glm::vec3 color{1.0f};
  float intensity = 1.0f;
  std::optional<float> range;
  glm::vec3 position{0.0f};
  glm::vec3 direction{0.0f, 0.0f, -1.0f};
  float inner_cone_angle = 0.0f;
  float outer_cone_angle = 0.785398163f; // pi / 4
};

enum class ProjectionType : uint8_t { Perspective, Orthographic };

// A glTF camera with the world transform of the first node that instances it.
struct SceneCamera {
  std::string name;
  std::string node_name;
  ProjectionType type = ProjectionType::Perspective;
  float yfov = 0.8f;
  std::optional<float> aspect_ratio;
  float xmag = 1.0f, ymag = 1.0f;
  float znear = 0.1f;
  std::optional<float> zfar; // absent: infinite projection (perspective only)
  glm::mat4 camera_to_world{1.0f};
};

// What the loader dropped or converted; reported in `dsr info` and the render stats.
// What loading dropped, replaced or made (docs/formats.md).
#define DSR_LOAD_COUNTERS(X)                                                                                           \
  X(point_primitives_skipped, "point_primitives_skipped", Sum)                                                         \
  X(line_primitives_skipped, "line_primitives_skipped", Sum)                                                           \
  X(nonfinite_triangles_dropped, "nonfinite_triangles_dropped", Sum)                                                   \
  X(primitives_without_material, "primitives_without_material", Sum)                                                   \
  X(normal_maps_without_tangents, "normal_maps_without_tangents", Sum) /* nor normals or uvs to generate them from */  \
  X(tangents_generated, "tangents_generated", Sum) /* primitives given MikkTSpace-construction tangents */             \
  X(tangent_vertices_split, "tangent_vertices_split", Sum)

struct LoadCounters {
  DSR_COUNTERS(LoadCounters, DSR_LOAD_COUNTERS)
};

struct Scene {
  std::string file;
  std::vector<Primitive> primitives;
  std::vector<Instance> instances; // traversal order: id.inst
  std::vector<Material> materials;
  std::vector<MipChain> mip_chains;
  std::vector<Sampler> samplers;
  std::vector<Light> lights;
  std::vector<SceneCamera> cameras; // only cameras placed by a node of the chosen scene
  std::vector<std::string> extensions_used;
  std::vector<std::string> extensions_required;
  int scene_index = 0;
  int scene_count = 0;
  int image_count = 0;
  int texture_count = 0;
  LoadCounters counters;
  Bounds bounds; // world-space bounds of every instance

  uint64_t triangle_count() const;
  const Material &material_of(const Primitive &p) const;
  // The material with this index; the glTF default material for -1 or any index past the list
  // (the G-buffer's id.mat writes 0xFFFFFFFE for it).
  const Material &material(int64_t index) const;
};

} // namespace dsr
