#include "dsr/gbuffer.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

namespace dsr {

namespace {
constexpr std::array<LayerInfo, kLayerCount> kLayers = {{
    {"Z", {"Z", "", ""}, 1, false},
    {"P", {"X", "Y", "Z"}, 3, false},
    {"N", {"X", "Y", "Z"}, 3, false},
    {"Ng", {"X", "Y", "Z"}, 3, false},
    {"albedo", {"R", "G", "B"}, 3, false},
    {"roughness", {"roughness", "", ""}, 1, false},
    {"metallic", {"metallic", "", ""}, 1, false},
    {"occlusion", {"occlusion", "", ""}, 1, false},
    {"emission", {"R", "G", "B"}, 3, false},
    {"uv", {"U", "V", ""}, 2, false},
    {"id", {"prim", "inst", "mat"}, 3, true},
    {"coverage", {"coverage", "", ""}, 1, true},
}};
} // namespace

const LayerInfo &layer_info(Layer layer) { return kLayers[size_t(layer)]; }

std::optional<Layer> layer_from_name(std::string_view name) {
  for (size_t i = 0; i < kLayerCount; ++i)
    if (kLayers[i].name == name) return Layer(i);
  return std::nullopt;
}

LayerSet LayerSet::all() {
  LayerSet s;
  for (size_t i = 0; i < kLayerCount; ++i)
    if (Layer(i) != Layer::Coverage) s.insert(Layer(i));
  return s;
}

std::string LayerSet::to_string() const {
  std::string out;
  for (size_t i = 0; i < kLayerCount; ++i)
    if (contains(Layer(i))) {
      if (!out.empty()) out += ',';
      out += kLayers[i].name;
    }
  return out;
}

void GBuffer::allocate(int w, int h, LayerSet requested, bool reversed) {
  width = w;
  height = h;
  layers = requested;
  layers.insert(Layer::Id);
  reversed_z = reversed;
  depth_block = 0;
  depth_block_min.clear();
  depth_block_max.clear();
  const size_t n = pixel_count();
  auto size_plane = [n](auto &plane, bool wanted) {
    if (!wanted) {
      plane.clear();
      plane.shrink_to_fit();
    } else {
      dsr::size_plane(plane, n);
    }
  };
  size_plane(depth, true);
  for (size_t i = 0; i < kLayerCount; ++i) {
    const LayerInfo &info = kLayers[i];
    for (int c = 0; c < 3; ++c)
      size_plane(planes[i][size_t(c)], !info.is_uint && c < info.channel_count && layers.contains(Layer(i)));
  }
  for (auto &plane : id)
    size_plane(plane, true);
  size_plane(coverage, layers.contains(Layer::Coverage));
}

float clear_value(Layer layer) { return layer == Layer::Z ? std::numeric_limits<float>::infinity() : 0.0f; }

} // namespace dsr

namespace dsr {

namespace {
float sign_not_zero(float v) { return v >= 0.0f ? 1.0f : -1.0f; }
int16_t snorm16(float v) { return int16_t(std::lround(std::clamp(v, -1.0f, 1.0f) * 32767.0f)); }
} // namespace

std::array<int16_t, 2> oct_encode_snorm16(const glm::vec3 &n) {
  const float l1 = std::abs(n.x) + std::abs(n.y) + std::abs(n.z);
  if (!(l1 > 0.0f) || !std::isfinite(l1)) return {0, 0}; // no direction: +Z
  glm::vec2 p = glm::vec2(n) / l1;
  if (n.z < 0.0f)
    p = glm::vec2((1.0f - std::abs(p.y)) * sign_not_zero(p.x), (1.0f - std::abs(p.x)) * sign_not_zero(p.y));
  return {snorm16(p.x), snorm16(p.y)};
}

glm::vec3 oct_decode_snorm16(const std::array<int16_t, 2> &q) {
  const glm::vec2 p(std::max(q[0] / 32767.0f, -1.0f), std::max(q[1] / 32767.0f, -1.0f));
  glm::vec3 n(p, 1.0f - std::abs(p.x) - std::abs(p.y));
  if (n.z < 0.0f) {
    const glm::vec2 folded((1.0f - std::abs(p.y)) * sign_not_zero(p.x), (1.0f - std::abs(p.x)) * sign_not_zero(p.y));
    n.x = folded.x;
    n.y = folded.y;
  }
  return glm::normalize(n);
}

} // namespace dsr
