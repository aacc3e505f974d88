#include <span>
#include <stdexcept>

#include <Imath/half.h>
#include <nlohmann/json.hpp>

#include "dsr/error.hpp"
#include "dsr/output.hpp"
#include "output/exr_image.hpp"

namespace dsr {

std::string dsr_version() { return DSR_VERSION; }

namespace {

std::string channel_name(const LayerInfo &info, int channel) {
  if (info.channel_count == 1) return std::string(info.name);
  return std::string(info.name) + "." + std::string(info.channels[size_t(channel)]);
}

// A camera's transforms as OpenEXR's standard attributes worldToCamera and worldToNDC (dsr's NDC
// is Direct3D clip space divided by w, docs/design.md §2, not OpenEXR's screen-window NDC) and
// dsr:projection.
void add_camera(std::vector<ExrAttribute> &attributes, const glm::mat4 &world_to_camera, const glm::mat4 &world_to_clip,
                const glm::mat4 &projection) {
  attributes.push_back({"worldToCamera", world_to_camera});
  attributes.push_back({"worldToNDC", world_to_clip});
  attributes.push_back({"dsr:projection", projection});
}

// A float plane of the image as a channel.
ExrChannel float_channel(std::string name, const float *data) { return {std::move(name), ExrPixel::Float, data}; }

} // namespace

bool is_lossy(ExrCompression c) {
  return c == ExrCompression::Pxr24 || c == ExrCompression::B44 || c == ExrCompression::Dwaa;
}

void write_exr(const std::filesystem::path &file, const RenderOutput &render, const ExrOptions &options) {
  for (size_t l = 0; l < kLayerCount; ++l)
    if (options.layers.contains(Layer(l)) && render.gbuffer.layers.contains(Layer(l)) &&
        !render.gbuffer.sky_cleared.contains(Layer(l)))
      throw std::logic_error(std::string("write_exr: layer ") + std::string(layer_info(Layer(l)).name) +
                             " was rendered without clearing its sky pixels (render_gbuffer's sky_layers)");
  const GBuffer &gb = render.gbuffer;
  const ShadedImage &beauty = render.beauty;
  const int w = beauty.width, h = beauty.height;
  if (is_lossy(options.compression))
    for (size_t l = 0; l < kLayerCount; ++l)
      if (options.layers.contains(Layer(l)) && gb.layers.contains(Layer(l)))
        throw Error("options.compression", "is lossy: refused for the G-buffer layer " +
                                               std::string(layer_info(Layer(l)).name) +
                                               " (a reference's layers are compared exactly)");
  if (options.zip_level < 1 || options.zip_level > 9)
    throw Error("options.zip_level", std::to_string(options.zip_level) + " is not a deflate level (1 to 9)");
  ExrImage image{w, h, {}, {}};
  std::vector<ExrAttribute> &attributes = image.attributes;
  add_camera(attributes, render.camera.world_to_camera, render.camera.world_to_clip(), render.camera.projection);
  attributes.push_back({"dsr:version", dsr_version()});
  attributes.push_back({"dsr:scene", options.scene_file});
  attributes.push_back({"dsr:camera", render.camera.source});
  attributes.push_back({"dsr:settings", options.settings_json});
  attributes.push_back({"dsr:beauty", options.beauty_note});
  attributes.push_back({"dsr:inputs", options.inputs_hash});
  if (!options.ignored_extensions.empty()) {
    std::string list;
    for (const std::string &ext : options.ignored_extensions)
      list += (list.empty() ? "" : ",") + ext;
    attributes.push_back({"dsr:ignoredExtensions", list});
  }
  attributes.push_back({"dsr:sampling", render.sampling});
  if (render.sample_count > 1)
    attributes.push_back({"dsr:gbuffer", "G-buffer layers, lights and layers are those of the first sample (at " +
                                             render.first_sample + " in the pixel), not a resolve"});
  if (!options.post_chain.empty()) attributes.push_back({"dsr:post", options.post_chain});

  std::vector<ExrChannel> &channels = image.channels;
  const size_t n = size_t(w) * size_t(h);
  std::array<Plane<Imath::half>, 4> half_beauty;
  const char *beauty_names[4] = {"R", "G", "B", "A"};
  for (size_t c = 0; c < 4; ++c) {
    if (options.half_beauty) {
      size_plane(half_beauty[c], n);
      for (size_t i = 0; i < n; ++i)
        half_beauty[c][i] = Imath::half(beauty.rgba[c][i]);
      channels.push_back({beauty_names[c], ExrPixel::Half, half_beauty[c].data()});
    } else {
      channels.push_back(float_channel(beauty_names[c], beauty.rgba[c].data()));
    }
  }
  for (size_t l = 0; l < kLayerCount; ++l) {
    const Layer layer = Layer(l);
    if (!options.layers.contains(layer) || !gb.layers.contains(layer)) continue;
    const LayerInfo &info = layer_info(layer);
    for (int c = 0; c < info.channel_count; ++c) {
      const void *data = layer == Layer::Id         ? static_cast<const void *>(gb.id[size_t(c)].data())
                         : layer == Layer::Coverage ? static_cast<const void *>(gb.coverage.data())
                                                    : static_cast<const void *>(gb.plane(layer, c));
      channels.push_back({channel_name(info, c), info.is_uint ? ExrPixel::Uint : ExrPixel::Float, data});
    }
  }
  // Shading layers: the two halves of the beauty, and the lights evaluated per pixel.
  const char *halves[2] = {"diffuse", "specular"};
  const char *rgb[3] = {"R", "G", "B"};
  for (int half = 0; half < 2; ++half) {
    const auto &planes = half == 0 ? beauty.diffuse : beauty.specular;
    if (planes[0].empty()) continue;
    for (size_t c = 0; c < 3; ++c)
      channels.push_back(float_channel(std::string(halves[half]) + "." + rgb[c], planes[c].data()));
  }
  // Each light's visibility, `visibility.<light index>`.
  for (size_t l = 0; l < beauty.visibility.size(); ++l)
    channels.push_back(float_channel("visibility." + std::to_string(l), beauty.visibility[l].data()));
  if (!beauty.ao.empty()) channels.push_back(float_channel("ao", beauty.ao.data()));
  for (const auto &[name, data] : options.extra_channels)
    channels.push_back(float_channel(name, data));
  for (const auto &[name, counts] : {std::pair{"lights", std::span<const uint32_t>(beauty.lights)},
                                     std::pair{"layers", std::span<const uint32_t>(render.transparent_layers)}})
    if (!counts.empty()) channels.push_back({name, ExrPixel::Uint, counts.data()});
  write_exr_image(file, image, {options.compression, options.zip_level, options.threads});
}

void write_exr_channels(const std::filesystem::path &file, int width, int height,
                        const std::vector<std::pair<std::string, const float *>> &channels,
                        const std::vector<std::pair<std::string, std::string>> &attributes) {
  ExrImage image{width, height, {}, {{"dsr:version", dsr_version()}}};
  for (const auto &[name, value] : attributes)
    image.attributes.push_back({name, value});
  for (const auto &[name, data] : channels)
    image.channels.push_back(float_channel(name, data));
  write_exr_image(file, image, {});
}

std::vector<std::pair<std::string, const float *>> post_channels(const PostResult &post, int width, int height,
                                                                 std::array<Plane<float>, 3> &display_values) {
  static constexpr const char *kRgb[3] = {"R", "G", "B"};
  std::vector<std::pair<std::string, const float *>> channels;
  for (const auto &[layer, image] : post.stages)
    for (size_t c = 0; c < 3; ++c)
      channels.emplace_back("post." + layer + "." + kRgb[c], image.rgb[c].data());
  const size_t n = size_t(width) * size_t(height);
  for (size_t c = 0; c < 3; ++c) {
    size_plane(display_values[c], n);
    for (size_t i = 0; i < n; ++i)
      display_values[c][i] = float(post.display[c][i]) / 255.0f;
    channels.emplace_back(std::string("post.display.") + kRgb[c], display_values[c].data());
  }
  return channels;
}

std::vector<std::filesystem::path> write_shadow_maps(const std::filesystem::path &dir, const ShadowMaps &maps,
                                                     const std::vector<Light> &lights) {
  static constexpr const char *kFaces[6] = {"+x", "-x", "+y", "-y", "+z", "-z"};
  static constexpr const char *kFormats[3] = {"d32f", "d16", "d24"}; // DepthFormat's order
  static constexpr const char *kTypes[3] = {"directional", "point", "spot"};
  std::error_code made;
  std::filesystem::create_directories(dir, made);
  if (made) throw Error(dir.string(), "cannot create the shadow-map folder: " + made.message());
  std::vector<std::filesystem::path> files;
  const ShadowMapSettings &s = maps.settings;
  for (size_t l = 0; l < maps.lights.size(); ++l) {
    const std::vector<ShadowMapView> &views = maps.lights[l].views;
    const std::vector<float> &cascades = maps.lights[l].cascade_depths;
    const bool faces = lights[l].type == LightType::Point, cascaded = cascades.size() > 2;
    for (size_t f = 0; f < views.size(); ++f) {
      const ShadowMapView &map = views[f];
      const std::string suffix = faces ? std::string("_") + kFaces[f] : cascaded ? "_c" + std::to_string(f) : "";
      const std::filesystem::path file = dir / ("light" + std::to_string(l) + suffix + ".exr");
      nlohmann::ordered_json j;
      j["light"] = l;
      j["type"] = kTypes[size_t(lights[l].type)];
      if (faces) j["face"] = kFaces[f];
      if (cascaded) {
        j["cascade"] = f;
        j["view_depths"] = {cascades[f], cascades[f + 1]};
      }
      j["size"] = map.size;
      j["depth_format"] = kFormats[size_t(s.format)];
      j["bias"] = {s.bias.constant, s.bias.slope_scaled, s.bias.clamp};
      if (!map.moments.empty()) { // the moment texture's channels beside the depth
        const glm::vec2 c = evsm_exponents(s.moments);
        j["moments"] = {{"format", s.moments.format == MomentFormat::Float16 ? "fp16" : "fp32"},
                        {"prefilter_sigma", s.moments.prefilter_sigma},
                        {"evsm_exponents", {c.x, c.y}}};
      }
      ExrImage image{map.size, map.size, {float_channel("Z", map.depth.data())}, {{"dsr:version", dsr_version()}}};
      add_camera(image.attributes, map.camera.world_to_camera, map.world_to_clip, map.camera.projection);
      image.attributes.push_back({"dsr:shadowMap", j.dump()});
      static constexpr const char *kMomentChannels[4] = {"R", "G", "B", "A"};
      for (size_t c = 0; c < map.moments.size(); ++c)
        image.channels.push_back(float_channel(kMomentChannels[c], map.moments[c].data()));
      write_exr_image(file, image, {});
      files.push_back(file);
    }
  }
  return files;
}

} // namespace dsr
