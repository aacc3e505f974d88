// The scene's own functions: placing a primitive (instances, their bounds) and reading materials.
#include "dsr/scene.hpp"

#include <glm/glm.hpp>

namespace dsr {

Bounds transform_bounds(const Bounds &b, const glm::mat4 &m) {
  Bounds out;
  if (b.empty()) return out;
  for (int i = 0; i < 8; ++i) {
    const glm::vec3 corner((i & 1) ? b.max.x : b.min.x, (i & 2) ? b.max.y : b.min.y, (i & 4) ? b.max.z : b.min.z);
    out.extend(glm::vec3(m * glm::vec4(corner, 1.0f)));
  }
  return out;
}

Instance make_instance(const glm::mat4 &world, int primitive, int node, const Bounds &bounds) {
  const glm::mat3 m(world);
  const glm::mat3 cofactor(glm::cross(m[1], m[2]), glm::cross(m[2], m[0]), glm::cross(m[0], m[1]));
  const float det = glm::determinant(m);
  Instance inst;
  inst.world = world;
  inst.normal_matrix = (det < 0.0f ? -1.0f : 1.0f) * cofactor;
  inst.primitive = primitive;
  inst.node = node;
  inst.flips_winding = det < 0.0f;
  inst.world_bounds = transform_bounds(bounds, world);
  return inst;
}

uint64_t Scene::triangle_count() const {
  uint64_t n = 0;
  for (const Instance &inst : instances)
    n += primitives[size_t(inst.primitive)].triangle_count();
  return n;
}

const Material &Scene::material(int64_t index) const {
  static const Material default_material = [] {
    Material m;
    m.name = "(glTF default material)";
    return m;
  }();
  return index >= 0 && size_t(index) < materials.size() ? materials[size_t(index)] : default_material;
}

const Material &Scene::material_of(const Primitive &p) const { return material(p.material); }

} // namespace dsr
