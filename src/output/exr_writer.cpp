#include <algorithm>
#include <cstring>
#include <memory>
#include <span>
#include <stdexcept>
#include <thread>

#include <Imath/half.h>
#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfMatrixAttribute.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfStandardAttributes.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <OpenEXR/ImfThreading.h>
#include <nlohmann/json.hpp>

#include "dsr/error.hpp"
#include "dsr/output.hpp"
#include "output/atomic_file.hpp"

namespace dsr {

std::string dsr_version() { return DSR_VERSION; }

namespace {

// GLM (column vectors, m[column][row]) and Imath (row vectors, x[row][column]) store the same
// transform with the same memory layout.
Imath::M44f to_imath(const glm::mat4 &m) {
  Imath::M44f out;
  std::memcpy(&out.x[0][0], &m[0][0], sizeof(float) * 16);
  return out;
}

std::string channel_name(const LayerInfo &info, int channel) {
  if (info.channel_count == 1) return std::string(info.name);
  return std::string(info.name) + "." + std::string(info.channels[size_t(channel)]);
}

Imf::Compression to_imf(ExrCompression c) {
  switch (c) {
  case ExrCompression::None: return Imf::NO_COMPRESSION;
  case ExrCompression::Rle: return Imf::RLE_COMPRESSION;
  case ExrCompression::Zips: return Imf::ZIPS_COMPRESSION;
  case ExrCompression::Zip: return Imf::ZIP_COMPRESSION;
  case ExrCompression::Piz: return Imf::PIZ_COMPRESSION;
  case ExrCompression::Pxr24: return Imf::PXR24_COMPRESSION;
  case ExrCompression::B44: return Imf::B44_COMPRESSION;
  case ExrCompression::Dwaa: return Imf::DWAA_COMPRESSION;
  }
  return Imf::ZIP_COMPRESSION;
}

// OpenEXR compresses the chunks of one file in parallel on its global thread pool; each chunk is
// compressed alone and written in order, so the bytes do not depend on the thread count.
void use_threads(int threads) {
  const int wanted = threads > 0 ? threads : int(std::max(1u, std::thread::hardware_concurrency()));
  if (Imf::globalThreadCount() != wanted) Imf::setGlobalThreadCount(wanted);
}

void write_header_and_pixels(const std::filesystem::path &file, const Imf::Header &header, const Imf::FrameBuffer &fb,
                             int height, int threads) {
  use_threads(threads);
  write_atomically(file, [&](const std::filesystem::path &tmp) {
    try {
      Imf::OutputFile out(tmp.c_str(), header);
      out.setFrameBuffer(fb);
      out.writePixels(height);
    } catch (const std::exception &e) {
      throw Error(file.string(), std::string("cannot write EXR: ") + e.what());
    }
  });
}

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
    throw Error("options.zip_level", std::to_string(options.zip_level) + " is not a zlib level (1 to 9)");
  Imf::Header header(w, h);
  header.compression() = to_imf(options.compression);
  header.zipCompressionLevel() = options.zip_level;
  Imf::addWorldToCamera(header, to_imath(render.camera.world_to_camera));
  // dsr's NDC is Direct3D clip space divided by w (docs/design.md §2), not OpenEXR's screen-window NDC.
  Imf::addWorldToNDC(header, to_imath(render.camera.world_to_clip()));
  header.insert("dsr:projection", Imf::M44fAttribute(to_imath(render.camera.projection)));
  header.insert("dsr:version", Imf::StringAttribute(dsr_version()));
  header.insert("dsr:scene", Imf::StringAttribute(options.scene_file));
  header.insert("dsr:camera", Imf::StringAttribute(render.camera.source));
  header.insert("dsr:settings", Imf::StringAttribute(options.settings_json));
  header.insert("dsr:beauty", Imf::StringAttribute(options.beauty_note));
  header.insert("dsr:inputs", Imf::StringAttribute(options.inputs_hash));
  if (!options.ignored_extensions.empty()) {
    std::string list;
    for (const std::string &ext : options.ignored_extensions)
      list += (list.empty() ? "" : ",") + ext;
    header.insert("dsr:ignoredExtensions", Imf::StringAttribute(list));
  }
  header.insert("dsr:sampling", Imf::StringAttribute(render.sampling));
  if (render.sample_count > 1)
    header.insert("dsr:gbuffer", Imf::StringAttribute("G-buffer layers, lights and layers are those of the first "
                                                      "sample (at " +
                                                      render.first_sample + " in the pixel), not a resolve"));

  Imf::FrameBuffer fb;
  const size_t n = size_t(w) * size_t(h);
  std::array<std::vector<Imath::half>, 4> half_beauty;
  const char *beauty_names[4] = {"R", "G", "B", "A"};
  for (size_t c = 0; c < 4; ++c) {
    if (options.half_beauty) {
      half_beauty[c].resize(n);
      for (size_t i = 0; i < n; ++i)
        half_beauty[c][i] = Imath::half(beauty.rgba[c][i]);
      header.channels().insert(beauty_names[c], Imf::Channel(Imf::HALF));
      fb.insert(beauty_names[c], Imf::Slice(Imf::HALF, reinterpret_cast<char *>(half_beauty[c].data()),
                                            sizeof(Imath::half), sizeof(Imath::half) * size_t(w)));
    } else {
      header.channels().insert(beauty_names[c], Imf::Channel(Imf::FLOAT));
      fb.insert(beauty_names[c],
                Imf::Slice(Imf::FLOAT, const_cast<char *>(reinterpret_cast<const char *>(beauty.rgba[c].data())),
                           sizeof(float), sizeof(float) * size_t(w)));
    }
  }
  for (size_t l = 0; l < kLayerCount; ++l) {
    const Layer layer = Layer(l);
    if (!options.layers.contains(layer) || !gb.layers.contains(layer)) continue;
    const LayerInfo &info = layer_info(layer);
    for (int c = 0; c < info.channel_count; ++c) {
      const std::string name = channel_name(info, c);
      const char *data = nullptr;
      if (layer == Layer::Id)
        data = reinterpret_cast<const char *>(gb.id[size_t(c)].data());
      else if (layer == Layer::Coverage)
        data = reinterpret_cast<const char *>(gb.coverage.data());
      else
        data = reinterpret_cast<const char *>(gb.plane(layer, c));
      const Imf::PixelType type = info.is_uint ? Imf::UINT : Imf::FLOAT;
      header.channels().insert(name, Imf::Channel(type));
      fb.insert(name, Imf::Slice(type, const_cast<char *>(data), 4, 4 * size_t(w)));
    }
  }
  // Shading layers: the two halves of the beauty, and the lights evaluated per pixel.
  const char *halves[2] = {"diffuse", "specular"};
  const char *rgb[3] = {"R", "G", "B"};
  for (int h = 0; h < 2; ++h) {
    const auto &planes = h == 0 ? beauty.diffuse : beauty.specular;
    if (planes[0].empty()) continue;
    for (int c = 0; c < 3; ++c) {
      const std::string name = std::string(halves[h]) + "." + rgb[c];
      header.channels().insert(name, Imf::Channel(Imf::FLOAT));
      fb.insert(name,
                Imf::Slice(Imf::FLOAT, const_cast<char *>(reinterpret_cast<const char *>(planes[size_t(c)].data())), 4,
                           4 * size_t(w)));
    }
  }
  auto insert_counts = [&](const char *name, std::span<const uint32_t> counts) {
    if (counts.empty()) return;
    header.channels().insert(name, Imf::Channel(Imf::UINT));
    fb.insert(name, Imf::Slice(Imf::UINT, const_cast<char *>(reinterpret_cast<const char *>(counts.data())), 4,
                               4 * size_t(w)));
  };
  // Each light's visibility, `visibility.<light index>`.
  for (size_t l = 0; l < beauty.visibility.size(); ++l) {
    const std::string name = "visibility." + std::to_string(l);
    header.channels().insert(name, Imf::Channel(Imf::FLOAT));
    fb.insert(name,
              Imf::Slice(Imf::FLOAT, const_cast<char *>(reinterpret_cast<const char *>(beauty.visibility[l].data())), 4,
                         4 * size_t(w)));
  }
  if (!beauty.ao.empty()) {
    header.channels().insert("ao", Imf::Channel(Imf::FLOAT));
    fb.insert("ao", Imf::Slice(Imf::FLOAT, const_cast<char *>(reinterpret_cast<const char *>(beauty.ao.data())), 4,
                               4 * size_t(w)));
  }
  for (const auto &[name, data] : options.extra_channels) {
    header.channels().insert(name, Imf::Channel(Imf::FLOAT));
    fb.insert(name, Imf::Slice(Imf::FLOAT, const_cast<char *>(reinterpret_cast<const char *>(data)), 4, 4 * size_t(w)));
  }
  if (!options.post_chain.empty()) header.insert("dsr:post", Imf::StringAttribute(options.post_chain));
  insert_counts("lights", beauty.lights);
  insert_counts("layers", render.transparent_layers);
  write_header_and_pixels(file, header, fb, h, options.threads);
}

void write_exr_channels(const std::filesystem::path &file, int width, int height,
                        const std::vector<std::pair<std::string, const float *>> &channels,
                        const std::vector<std::pair<std::string, std::string>> &attributes) {
  Imf::Header header(width, height);
  header.compression() = Imf::ZIP_COMPRESSION;
  header.zipCompressionLevel() = kDefaultZipLevel;
  header.insert("dsr:version", Imf::StringAttribute(dsr_version()));
  for (const auto &[name, value] : attributes)
    header.insert(name, Imf::StringAttribute(value));
  Imf::FrameBuffer fb;
  for (const auto &[name, data] : channels) {
    header.channels().insert(name, Imf::Channel(Imf::FLOAT));
    fb.insert(name,
              Imf::Slice(Imf::FLOAT, const_cast<char *>(reinterpret_cast<const char *>(data)), 4, 4 * size_t(width)));
  }
  write_header_and_pixels(file, header, fb, height, 0);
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
      Imf::Header header(map.size, map.size);
      header.compression() = Imf::ZIP_COMPRESSION;
      header.zipCompressionLevel() = kDefaultZipLevel;
      header.insert("dsr:version", Imf::StringAttribute(dsr_version()));
      Imf::addWorldToCamera(header, to_imath(map.camera.world_to_camera));
      Imf::addWorldToNDC(header, to_imath(map.world_to_clip));
      header.insert("dsr:projection", Imf::M44fAttribute(to_imath(map.camera.projection)));
      header.insert("dsr:shadowMap", Imf::StringAttribute(j.dump()));
      Imf::FrameBuffer fb;
      const auto add = [&](const char *name, const Plane<float> &plane) {
        header.channels().insert(name, Imf::Channel(Imf::FLOAT));
        fb.insert(name, Imf::Slice(Imf::FLOAT, const_cast<char *>(reinterpret_cast<const char *>(plane.data())), 4,
                                   4 * size_t(map.size)));
      };
      add("Z", map.depth);
      static constexpr const char *kMomentChannels[4] = {"R", "G", "B", "A"};
      for (size_t c = 0; c < map.moments.size(); ++c)
        add(kMomentChannels[c], map.moments[c]);
      write_header_and_pixels(file, header, fb, map.size, 0);
      files.push_back(file);
    }
  }
  return files;
}

} // namespace dsr
