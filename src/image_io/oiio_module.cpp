// libdsr_image_io.so: the OpenImageIO half of dsr's image work (src/image_io/image_io.hpp says why
// it is a module of its own). Nothing outside src/image_io/ includes OpenImageIO.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <sstream>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>
#include <glm/glm.hpp>

#include "dsr/error.hpp"
#include "image_io/image_io.hpp"

namespace dsr {
namespace {

// ---- Texture decoding ----

// Decoding more than this many texels is refused: a hostile header must not make dsr allocate
// without bound (16384 x 16384 is the largest texture a GPU commonly accepts).
constexpr int64_t kMaxTexels = int64_t(16384) * 16384;

DecodedImage decode(const unsigned char *bytes, size_t size, const char *hint, const std::string &where,
                    MemoryBudget &budget) {
  OIIO::Filesystem::IOMemReader reader(bytes, size);
  OIIO::ImageSpec config;
  // glTF colors are straight (unassociated) alpha; OIIO would premultiply PNGs otherwise.
  config.attribute("oiio:UnassociatedAlpha", 1);
  void *proxy = &reader;
  config.attribute("oiio:ioproxy", OIIO::TypeDesc::PTR, &proxy);
  auto in = OIIO::ImageInput::open(hint, &config);
  if (!in) throw Error(where, "cannot decode image: " + OIIO::geterror());
  const OIIO::ImageSpec &spec = in->spec();
  if (spec.width <= 0 || spec.height <= 0 || int64_t(spec.width) * spec.height > kMaxTexels)
    throw Error(where, "image size " + std::to_string(spec.width) + "x" + std::to_string(spec.height) +
                           " is empty or larger than 16384x16384");
  const uint64_t texels = uint64_t(spec.width) * uint64_t(spec.height);
  budget.charge(texels * sizeof(glm::vec4) * 4 / 3, where,
                "a " + std::to_string(spec.width) + "x" + std::to_string(spec.height) + " texture and its mip chain");
  const int channels = std::min(spec.nchannels, 4);
  DecodedImage out;
  out.width = spec.width;
  out.height = spec.height;
  out.eight_bit = spec.format == OIIO::TypeDesc::UINT8;
  out.texels.assign(size_t(spec.width) * size_t(spec.height), glm::vec4(0.0f, 0.0f, 0.0f, 1.0f));
  // Decode straight into the RGBA texels: `channels` floats per texel, 16 bytes apart.
  if (!in->read_image(0, 0, 0, channels, OIIO::TypeDesc::FLOAT, out.texels.data(), sizeof(glm::vec4)))
    throw Error(where, "cannot decode image: " + in->geterror());
  if (channels <= 2)
    for (glm::vec4 &t : out.texels)
      t = glm::vec4(t.r, t.r, t.r, channels == 2 ? t.g : 1.0f); // gray (+ alpha)
  return out;
}

// ---- PNG encoding ----

// Encoded in memory: the caller writes the file with every error checked (OpenImageIO's PNG writer
// does not report a full disk).
std::vector<unsigned char> encode(const OIIO::ImageSpec &spec, OIIO::TypeDesc given, const void *pixels,
                                  const std::string &where) {
  std::vector<unsigned char> png;
  OIIO::Filesystem::IOVecOutput memory(png);
  auto out = OIIO::ImageOutput::create("png");
  if (!out || !out->set_ioproxy(&memory)) throw Error(where, "cannot create a PNG writer: " + OIIO::geterror());
  if (!out->open(where, spec) || !out->write_image(given, pixels) || !out->close())
    throw Error(where, "cannot encode the PNG: " + out->geterror());
  return png;
}

std::vector<unsigned char> encode_png(int width, int height, int channels, const unsigned char *pixels,
                                      const std::string &where) {
  return encode(OIIO::ImageSpec(width, height, channels, OIIO::TypeDesc::UINT8), OIIO::TypeDesc::UINT8, pixels, where);
}

// ---- The heat map (dsr compare --heatmap) ----

// Matplotlib's viridis (perceptually uniform, ordered dark to bright) at 9 stops, linearly
// interpolated between them.
glm::vec3 viridis(float t) {
  static const float stops[9][3] = {{0.267f, 0.005f, 0.329f}, {0.283f, 0.141f, 0.458f}, {0.254f, 0.265f, 0.530f},
                                    {0.207f, 0.372f, 0.553f}, {0.164f, 0.471f, 0.558f}, {0.128f, 0.567f, 0.551f},
                                    {0.135f, 0.659f, 0.518f}, {0.477f, 0.821f, 0.318f}, {0.993f, 0.906f, 0.144f}};
  t = std::clamp(std::isfinite(t) ? t : 0.0f, 0.0f, 1.0f) * 8.0f;
  const int k = std::min(int(t), 7);
  const float f = t - float(k);
  return glm::mix(glm::vec3(stops[k][0], stops[k][1], stops[k][2]),
                  glm::vec3(stops[k + 1][0], stops[k + 1][1], stops[k + 1][2]), f);
}

constexpr float kLogDecades = 4.0f;     // HeatmapScale::Log spans this many decades below the top
constexpr glm::vec3 kNotCompared{0.5f}; // grey: masked, background or non-finite
constexpr int kLegendHeight = 40;       // pixels below the map: the colour bar and its numbers
constexpr int kLegendFontSize = 14;
constexpr const char *kLegendFont = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf"; // fonts-dejavu-core

// The colour-bar position (0..1) of an error under the scale whose top is `top`.
float scaled(float error, float top, HeatmapScale scale) {
  if (!(top > 0.0f)) return 0.0f;
  if (scale != HeatmapScale::Log) return error / top;
  if (!(error > 0.0f)) return 0.0f;
  return 1.0f + std::log10(error / top) / kLogDecades;
}

std::vector<unsigned char> encode_heatmap_png(const CompareReport &report, HeatmapScale scale,
                                              const std::string &where) {
  const int W = report.width, H = report.height;
  OIIO::ImageBuf buf;
  const float top = scale == HeatmapScale::P99 ? float(report.pixel_error.p99) : float(report.pixel_error.max_abs);
  buf.reset(OIIO::ImageSpec(W, H + kLegendHeight, 3, OIIO::TypeDesc::FLOAT));
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const size_t i = size_t(y) * size_t(W) + size_t(x);
      const glm::vec3 c = report.compared[i] ? viridis(scaled(report.error[i], top, scale)) : kNotCompared;
      buf.setpixel(x, y, &c[0]);
    }
  for (int y = H; y < H + kLegendHeight; ++y)
    for (int x = 0; x < W; ++x) {
      const glm::vec3 c = y < H + 12 ? viridis(float(x) / float(std::max(1, W - 1))) : glm::vec3(1.0f);
      buf.setpixel(x, y, &c[0]);
    }
  std::ostringstream lo, hi, label;
  lo << std::setprecision(3) << (scale == HeatmapScale::Log ? top * std::pow(10.0f, -kLogDecades) : 0.0f);
  hi << std::setprecision(3) << top << (scale == HeatmapScale::P99 && report.pixel_error.max_abs > top ? "+" : "");
  label << (scale == HeatmapScale::Log   ? "abs error, log"
            : scale == HeatmapScale::P99 ? "abs error, to p99"
                                         : "abs error");
  const float black[3] = {0.0f, 0.0f, 0.0f};
  const int baseline = H + kLegendHeight - 8;
  if (!OIIO::ImageBufAlgo::render_text(buf, 2, baseline, lo.str(), kLegendFontSize, kLegendFont, black) ||
      !OIIO::ImageBufAlgo::render_text(buf, std::max(2, W - 8 * int(hi.str().size()) - 4), baseline, hi.str(),
                                       kLegendFontSize, kLegendFont, black) ||
      !OIIO::ImageBufAlgo::render_text(buf, std::max(24, W / 2 - 60), baseline, label.str(), kLegendFontSize,
                                       kLegendFont, black))
    throw Error(where, "cannot draw the legend: " + buf.geterror() + " (needs fonts-dejavu-core)");
  OIIO::ImageSpec spec = buf.spec();
  spec.set_format(OIIO::TypeDesc::UINT8);
  std::vector<float> pixels(size_t(spec.width) * size_t(spec.height) * 3);
  buf.get_pixels(buf.roi(), OIIO::TypeDesc::FLOAT, pixels.data());
  return encode(spec, OIIO::TypeDesc::FLOAT, pixels.data(), where);
}

// ---- Images for dsr compare ----

int code_bits_of(const OIIO::ImageSpec &spec, int c) {
  switch (spec.channelformat(c).basetype) {
  case OIIO::TypeDesc::UINT8:
  case OIIO::TypeDesc::INT8: return 8;
  case OIIO::TypeDesc::UINT16:
  case OIIO::TypeDesc::INT16: return 16;
  default: return 0;
  }
}

CompareImage read_image(const std::filesystem::path &file, MemoryBudget &budget) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec))
    throw Error(file.string(), std::filesystem::exists(file, ec) ? "is not a regular file" : "does not exist");
  OIIO::ImageSpec config;
  config.attribute("oiio:UnassociatedAlpha", 1); // PNG's colour as stored, not multiplied by its alpha
  auto in = OIIO::ImageInput::open(file.string(), &config);
  if (!in) throw Error(file.string(), "cannot read: " + OIIO::geterror());
  const OIIO::ImageSpec spec = in->spec();
  const int nch = spec.nchannels;
  const ImageWindows w{spec.x,      spec.y,      spec.width,      spec.height,
                       spec.full_x, spec.full_y, spec.full_width, spec.full_height};
  std::vector<ImageChannel> channels(size_t(std::max(nch, 0)));
  for (int c = 0; c < nch; ++c) {
    channels[size_t(c)].name = spec.channel_name(c);
    channels[size_t(c)].code_bits = code_bits_of(spec, c);
    channels[size_t(c)].integer_id = spec.channelformat(c).basetype == OIIO::TypeDesc::UINT32; // kept exactly
  }
  // Scanline files are read in strips of rows, tiled ones whole (OpenImageIO reads tiles by read_image).
  const bool tiled = spec.tile_width > 0;
  const int strip_rows = tiled ? spec.height : std::max(1, std::min(spec.height, kCompareStripRows));
  CompareImage img = allocate_compare_image(file, w, std::move(channels), strip_rows, budget);
  std::vector<float> strip(size_t(strip_rows) * size_t(spec.width) * size_t(nch));
  std::vector<uint32_t> id_strip(size_t(strip_rows) * size_t(spec.width));
  for (int y0 = spec.y; y0 < spec.y + spec.height; y0 += strip_rows) {
    const int y1 = std::min(spec.y + spec.height, y0 + strip_rows);
    const bool read = tiled ? in->read_image(0, 0, 0, nch, OIIO::TypeDesc::FLOAT, strip.data())
                            : in->read_scanlines(0, 0, y0, y1, 0, 0, nch, OIIO::TypeDesc::FLOAT, strip.data());
    if (!read) throw Error(file.string(), "cannot read pixels: " + in->geterror());
    for (int c = 0; c < nch; ++c) {
      ImageChannel &ch = img.channels[size_t(c)];
      place_strip(img, w, y0, y1,
                  [&](size_t from, size_t to) { ch.values[to] = strip[from * size_t(nch) + size_t(c)]; });
      if (!ch.integer_id) continue;
      const bool ids = tiled ? in->read_image(0, 0, c, c + 1, OIIO::TypeDesc::UINT32, id_strip.data())
                             : in->read_scanlines(0, 0, y0, y1, 0, c, c + 1, OIIO::TypeDesc::UINT32, id_strip.data());
      if (!ids) throw Error(file.string(), "cannot read channel " + ch.name + ": " + in->geterror());
      place_strip(img, w, y0, y1, [&](size_t from, size_t to) { ch.ids[to] = id_strip[from]; });
    }
  }
  return img;
}

// ---- dsr batch's check of a finished output ----

bool decodes_fully(const std::filesystem::path &file) {
  try {
    auto in = OIIO::ImageInput::open(file.string());
    if (!in) return false;
    std::vector<unsigned char> pixels(size_t(in->spec().image_bytes()));
    return in->read_image(0, 0, 0, in->spec().nchannels, OIIO::TypeDesc::UINT8, pixels.data());
  } catch (const std::exception &) {
    return false;
  }
}

constexpr ImageIoModule kModule = {kImageIoAbi, decode, encode_png, encode_heatmap_png, read_image, decodes_fully};

} // namespace
} // namespace dsr

// The module's one entry point (dlsym), with C linkage so that its name is fixed.
extern "C" __attribute__((visibility("default"))) const dsr::ImageIoModule *dsr_image_io_module() {
  return &dsr::kModule;
}
