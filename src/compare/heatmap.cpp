#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>
#include <glm/glm.hpp>

#include "dsr/compare.hpp"
#include "dsr/error.hpp"
#include "output/atomic_file.hpp"

namespace dsr {

namespace {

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

} // namespace

void write_heatmap(const std::filesystem::path &file, const CompareReport &report, HeatmapScale scale) {
  const int W = report.width, H = report.height;
  const std::string ext = file.extension().string();
  OIIO::ImageBuf buf;
  if (ext == ".exr") {
    buf.reset(OIIO::ImageSpec(W, H, 1, OIIO::TypeDesc::FLOAT));
    buf.set_pixels(OIIO::ROI(0, W, 0, H, 0, 1, 0, 1), OIIO::TypeDesc::FLOAT, report.error.data());
    buf.specmod().channelnames = {"error"};
  } else if (ext == ".png") {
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
      throw Error(file.string(), "cannot draw the legend: " + buf.geterror() + " (needs fonts-dejavu-core)");
  } else {
    throw Error(file.string(), "a heat map is .png or .exr");
  }
  if (ext == ".exr") { // OpenEXR reports every write error itself
    write_atomically(file, [&](const std::filesystem::path &tmp) {
      if (!buf.write(tmp.string(), OIIO::TypeDesc::FLOAT))
        throw Error(file.string(), "cannot write the heat map: " + buf.geterror());
    });
    return;
  }
  // A PNG is encoded in memory and written with every error checked (OpenImageIO's PNG writer
  // does not report a full disk).
  std::vector<unsigned char> png;
  OIIO::Filesystem::IOVecOutput memory(png);
  auto out = OIIO::ImageOutput::create("png");
  OIIO::ImageSpec spec = buf.spec();
  spec.set_format(OIIO::TypeDesc::UINT8);
  std::vector<float> pixels(size_t(spec.width) * size_t(spec.height) * 3);
  buf.get_pixels(buf.roi(), OIIO::TypeDesc::FLOAT, pixels.data());
  if (!out || !out->set_ioproxy(&memory) || !out->open(file.string(), spec) ||
      !out->write_image(OIIO::TypeDesc::FLOAT, pixels.data()) || !out->close())
    throw Error(file.string(), "cannot encode the heat map: " + (out ? out->geterror() : OIIO::geterror()));
  write_atomically(file, [&](const std::filesystem::path &tmp) {
    write_file_bytes(tmp, std::string_view(reinterpret_cast<const char *>(png.data()), png.size()), file);
  });
}

} // namespace dsr
