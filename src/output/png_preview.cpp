#include <algorithm>
#include <cmath>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include "dsr/error.hpp"
#include "dsr/output.hpp"
#include "dsr/texture.hpp"
#include "output/atomic_file.hpp"

namespace dsr {

void write_png_preview(const std::filesystem::path &file, const ShadedImage &beauty) {
  const size_t n = size_t(beauty.width) * size_t(beauty.height);
  std::vector<unsigned char> rgb(n * 3);
  for (size_t i = 0; i < n; ++i)
    for (size_t c = 0; c < 3; ++c) {
      const float v = beauty.rgba[c][i];
      const double clamped = std::isfinite(v) ? std::clamp(double(v), 0.0, 1.0) : 0.0;
      rgb[i * 3 + c] = static_cast<unsigned char>(std::lround(linear_to_srgb(clamped) * 255.0));
    }
  // Encoded in memory, then written with every error checked (OpenImageIO's PNG writer does not
  // report a full disk).
  std::vector<unsigned char> png;
  OIIO::Filesystem::IOVecOutput memory(png);
  auto out = OIIO::ImageOutput::create("png");
  if (!out || !out->set_ioproxy(&memory)) throw Error(file.string(), "cannot create a PNG writer: " + OIIO::geterror());
  const OIIO::ImageSpec spec(beauty.width, beauty.height, 3, OIIO::TypeDesc::UINT8);
  if (!out->open(file.string(), spec) || !out->write_image(OIIO::TypeDesc::UINT8, rgb.data()) || !out->close())
    throw Error(file.string(), "cannot encode the PNG: " + out->geterror());
  write_atomically(file, [&](const std::filesystem::path &tmp) {
    write_file_bytes(tmp, std::string_view(reinterpret_cast<const char *>(png.data()), png.size()), file);
  });
}

} // namespace dsr
