// The G-buffer: one structure-of-arrays plane per channel, allocated only for the layers a
// render needs (DESIGN.md §6 names the layers and channels).
#pragma once

#include <array>
#include <bitset>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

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
  // The depth buffer (window z, DESIGN.md §3). Always present: it is what the depth test uses.
  std::vector<float> depth;
  // Float planes, indexed [layer][channel]; empty vectors for layers not allocated.
  std::array<std::array<std::vector<float>, 3>, kLayerCount> planes;
  // uint planes: id.prim, id.inst, id.mat, and the coverage counter.
  std::array<std::vector<uint32_t>, 3> id;
  std::vector<uint32_t> coverage;

  size_t pixel_count() const { return size_t(width) * size_t(height); }
  float *plane(Layer l, int channel) { return planes[size_t(l)][size_t(channel)].data(); }
  const float *plane(Layer l, int channel) const { return planes[size_t(l)][size_t(channel)].data(); }
  bool covered(size_t pixel) const { return id[1][pixel] != kNoHit; }

  // Sizes the planes of `layers` (plus the depth buffer and id planes, which the geometry pass
  // always needs to know what each pixel sees) and frees the others. Contents are left to the
  // writer, which writes every pixel: a G-buffer reused for the next frame is not cleared twice.
  void allocate(int width, int height, LayerSet layers, bool reversed_z);
};

// Asks the kernel to back [data, data + bytes) with transparent huge pages where it can (2 MB
// pages: a 1080p plane then costs 4 page faults instead of 2,000). Only advice: no effect on
// contents, and none where THP is off.
void advise_huge_pages(void *data, size_t bytes);

// Sizes a full-image plane to n elements. Growing it allocates anew (the old contents are not
// kept: a plane's writer writes every element) with the huge-page advice given before first touch.
template <typename T> void size_plane(std::vector<T> &plane, size_t n) {
  if (plane.capacity() < n) {
    std::vector<T>().swap(plane);
    plane.reserve(n);
    advise_huge_pages(plane.data(), n * sizeof(T));
  }
  plane.resize(n);
}

// What a float plane holds where nothing is hit: infinity for Z, 0 elsewhere.
float clear_value(Layer layer);

} // namespace dsr
