#include "scene/tangents.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>
#include <vector>

namespace dsr {
namespace {

glm::vec3 normalized_or_zero(const glm::vec3 &v) {
  const float len = glm::length(v);
  return len > 0.0f && std::isfinite(len) ? v / len : glm::vec3(0.0f);
}

// Any unit vector perpendicular to n (for vertices whose triangles give no texture direction).
glm::vec3 perpendicular(const glm::vec3 &n) {
  const glm::vec3 axis = std::abs(n.x) < 0.9f ? glm::vec3(1, 0, 0) : glm::vec3(0, 1, 0);
  return normalized_or_zero(glm::cross(n, axis));
}

} // namespace

void generate_tangents(Primitive &prim, int texcoord, TangentCounters &counters) {
  const auto &uv = prim.texcoords[size_t(texcoord)];
  if (uv.empty() || prim.normals.empty()) return;
  const size_t vertex_count = prim.positions.size();
  // Weld vertices with equal position, normal and uv, as MikkTSpace does.
  std::map<std::tuple<float, float, float, float, float, float, float, float>, uint32_t> weld_of;
  std::vector<uint32_t> welded(vertex_count);
  for (uint32_t v = 0; v < vertex_count; ++v) {
    const glm::vec3 &p = prim.positions[v], &n = prim.normals[v];
    const auto key = std::make_tuple(p.x, p.y, p.z, n.x, n.y, n.z, uv[v].x, uv[v].y);
    welded[v] = weld_of.emplace(key, uint32_t(weld_of.size())).first->second;
  }
  // Accumulate per (welded vertex, orientation).
  struct Group {
    glm::vec3 sum{0.0f};
  };
  std::map<std::pair<uint32_t, bool>, Group> groups;
  const size_t corners = prim.indices.size();
  std::vector<std::pair<uint32_t, bool>> corner_group(corners);
  for (size_t t = 0; t + 2 < corners; t += 3) {
    const uint32_t *tri = &prim.indices[t];
    const glm::vec3 d1 = prim.positions[tri[1]] - prim.positions[tri[0]];
    const glm::vec3 d2 = prim.positions[tri[2]] - prim.positions[tri[0]];
    // MikkTSpace works in OpenGL texture space (v up); glTF's v points down, so it is flipped
    // first, as glTF exporters do. Without the flip every sign (w) comes out inverted.
    const auto gl = [&](uint32_t v) { return glm::vec2(uv[v].x, -uv[v].y); };
    const glm::vec2 t21 = gl(tri[1]) - gl(tri[0]), t31 = gl(tri[2]) - gl(tri[0]);
    const float area_st = t21.x * t31.y - t21.y * t31.x;
    const bool preserving = area_st > 0.0f;
    glm::vec3 face_tangent(0.0f);
    if (area_st != 0.0f)
      face_tangent = (preserving ? 1.0f : -1.0f) * normalized_or_zero(t31.y * d1 - t21.y * d2);
    else
      ++counters.degenerate_uv_triangles;
    for (int k = 0; k < 3; ++k) {
      const uint32_t v = tri[k];
      const glm::vec3 &n = prim.normals[v];
      const auto key = std::make_pair(welded[v], preserving);
      corner_group[t + size_t(k)] = key;
      Group &g = groups[key];
      // The corner angle between its two edges, both projected onto the normal's plane.
      const glm::vec3 e1 = prim.positions[tri[(k + 1) % 3]] - prim.positions[v];
      const glm::vec3 e2 = prim.positions[tri[(k + 2) % 3]] - prim.positions[v];
      const glm::vec3 p1 = normalized_or_zero(e1 - n * glm::dot(n, e1)),
                      p2 = normalized_or_zero(e2 - n * glm::dot(n, e2));
      const float angle = std::acos(std::clamp(glm::dot(p1, p2), -1.0f, 1.0f));
      g.sum += angle * normalized_or_zero(face_tangent - n * glm::dot(n, face_tangent));
    }
  }
  // One output vertex per (original vertex, group); the first group keeps the vertex.
  std::map<std::pair<uint32_t, std::pair<uint32_t, bool>>, uint32_t> output_of;
  std::vector<bool> used(vertex_count, false);
  prim.tangents.assign(vertex_count, glm::vec4(0.0f));
  for (size_t c = 0; c < corners; ++c) {
    const uint32_t v = prim.indices[c];
    const auto key = std::make_pair(v, corner_group[c]);
    auto it = output_of.find(key);
    if (it == output_of.end()) {
      uint32_t out = v;
      if (used[v]) { // this vertex already carries another group's tangent: split it
        out = uint32_t(prim.positions.size());
        prim.positions.push_back(prim.positions[v]);
        prim.normals.push_back(prim.normals[v]);
        for (auto &set : prim.texcoords)
          if (!set.empty()) set.push_back(set[v]);
        if (!prim.colors.empty()) prim.colors.push_back(prim.colors[v]);
        prim.tangents.emplace_back(0.0f);
        ++counters.vertices_split;
      }
      used[v] = true;
      const Group &g = groups[corner_group[c]];
      glm::vec3 tangent = normalized_or_zero(g.sum);
      if (tangent == glm::vec3(0.0f)) tangent = perpendicular(prim.normals[v]);
      prim.tangents[out] = glm::vec4(tangent, corner_group[c].second ? 1.0f : -1.0f);
      it = output_of.emplace(key, out).first;
    }
    prim.indices[c] = it->second;
  }
}

} // namespace dsr
