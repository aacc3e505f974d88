// The G-buffer: one structure-of-arrays plane per channel, allocated only for the layers a
// render needs (docs/formats.md names the layers and channels).
#pragma once

#include <array>
#include <bitset>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <glm/glm.hpp>

#include "dsr/plane.hpp"

namespace dsr {

enum class Layer : uint8_t {
  Z,
  P,
  N,
  Ng,
  Albedo,
  Roughness,
  Metallic,
  Occlusion,
  Emission,
  UV,
  Id,
  Coverage, // debug: how many triangles covered each sample, ignoring depth
  Count
};
constexpr size_t kLayerCount = static_cast<size_t>(Layer::Count);

struct LayerInfo {
  std::string_view name;
  std::array<std::string_view, 3> channels; // EXR channel suffixes
  int channel_count;
  bool is_uint;
};

const LayerInfo &layer_info(Layer layer);
std::optional<Layer> layer_from_name(std::string_view name);

class LayerSet {
public:
  LayerSet() = default;
  LayerSet(std::initializer_list<Layer> layers) {
    for (Layer l : layers)
      insert(l);
  }
  void insert(Layer l) { bits_.set(static_cast<size_t>(l)); }
  void erase(Layer l) { bits_.reset(static_cast<size_t>(l)); }
  bool contains(Layer l) const { return bits_.test(static_cast<size_t>(l)); }
  LayerSet operator&(const LayerSet &o) const { return LayerSet(bits_ & o.bits_); }
  LayerSet operator|(const LayerSet &o) const { return LayerSet(bits_ | o.bits_); }
  bool operator==(const LayerSet &o) const = default;
  static LayerSet all();
  std::string to_string() const; // comma-separated layer names

private:
  explicit LayerSet(std::bitset<kLayerCount> b) : bits_(b) {}
  std::bitset<kLayerCount> bits_;
};

constexpr uint32_t kNoHit = 0xFFFFFFFFu;
// id.mat of a primitive without a material (it uses the glTF default material).
constexpr uint32_t kDefaultMaterialId = 0xFFFFFFFEu;

struct GBuffer {
  int width = 0, height = 0;
  LayerSet layers;
  // The layers whose planes hold their clear value at sky pixels; the others hold unspecified
  // values there (render_gbuffer's sky_layers). Z and the ids always mark the sky.
  LayerSet sky_cleared;
  bool reversed_z = false;
  // The depth buffer (window z, docs/design.md §3). Always present: it is what the depth test uses.
  Plane<float> depth;
  // Float planes, indexed [layer][channel]; empty vectors for layers not allocated.
  std::array<std::array<Plane<float>, 3>, kLayerCount> planes;
  // uint planes: id.prim, id.inst, id.mat, and the coverage counter.
  std::array<Plane<uint32_t>, 3> id;
  Plane<uint32_t> coverage;
  // The least and greatest Z of the covered pixels of each block of depth_block x depth_block
  // pixels (row-major; +infinity and -infinity for a block of sky): what light culling needs of Z,
  // as the depth-tile metadata a GPU keeps beside its depth buffer. Empty when not known:
  // allocate() empties them; the geometry pass fills them when Z is one of its layers.
  int depth_block = 0;
  std::vector<float> depth_block_min, depth_block_max;

  size_t pixel_count() const { return size_t(width) * size_t(height); }
  float *plane(Layer l, int channel) { return planes[size_t(l)][size_t(channel)].data(); }
  const float *plane(Layer l, int channel) const { return planes[size_t(l)][size_t(channel)].data(); }
  bool covered(size_t pixel) const { return id[1][pixel] != kNoHit; }

  // Sizes the planes of `layers` (plus the depth buffer and id planes, which the geometry pass
  // always needs to know what each pixel sees) and frees the others. Contents are left to the
  // writer, which writes every pixel: a G-buffer reused for the next frame is not cleared twice.
  void allocate(int width, int height, LayerSet layers, bool reversed_z);
};

// What a float plane holds where nothing is hit: infinity for Z, 0 elsewhere.
float clear_value(Layer layer);

// How a G-buffer stores what the lighting stage reads, as a GPU's G-buffer formats would. dsr's
// planes stay float32 whatever the choice (every layer is exported as it is): the choices make the
// values what those formats would give, so that the error they cost is measured, not dsr's speed.
enum class NormalEncoding : uint8_t {
  Float32,     // the shading normal as three floats
  Octahedral16 // as two 16-bit snorm octahedral coordinates (RG16_SNORM), decoded when written
};
enum class PositionSource : uint8_t {
  Stored,   // the interpolated world position
  FromDepth // rebuilt from the pixel's sample position and window depth (float32 D32 depth)
};
struct GBufferFormat {
  NormalEncoding normals = NormalEncoding::Float32;
  PositionSource position = PositionSource::Stored;
};

// Octahedral mapping of a unit vector (Cigolle et al. 2014, "A Survey of Efficient Representations
// for Independent Unit Vectors", JCGT 3(2)) quantized to snorm16: round(clamp(u, -1, 1) * 32767).
std::array<int16_t, 2> oct_encode_snorm16(const glm::vec3 &n);
// The unit vector of two snorm16 octahedral coordinates.
glm::vec3 oct_decode_snorm16(const std::array<int16_t, 2> &q);

} // namespace dsr
