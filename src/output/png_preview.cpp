#include <algorithm>
#include <cmath>

#include "dsr/display.hpp"
#include "dsr/error.hpp"
#include "dsr/output.hpp"
#include "image_io/image_io.hpp"
#include "output/atomic_file.hpp"

namespace dsr {

void write_display_png(const std::filesystem::path &file, int width, int height,
                       const std::array<Plane<uint8_t>, 3> &codes) {
  const size_t n = size_t(width) * size_t(height);
  std::vector<unsigned char> rgb(n * 3);
  for (size_t i = 0; i < n; ++i)
    for (size_t c = 0; c < 3; ++c)
      rgb[i * 3 + c] = codes[c][i];
  // Encoded in memory, then written with every error checked (OpenImageIO's PNG writer does not
  // report a full disk).
  const std::vector<unsigned char> png =
      image_io("writing the PNG " + file.string()).encode_png(width, height, 3, rgb.data(), file.string());
  write_atomically(file, [&](const std::filesystem::path &tmp) {
    write_file_bytes(tmp, std::string_view(reinterpret_cast<const char *>(png.data()), png.size()), file);
  });
}

void write_png_preview(const std::filesystem::path &file, const ShadedImage &beauty) {
  const size_t n = size_t(beauty.width) * size_t(beauty.height);
  std::array<Plane<uint8_t>, 3> codes;
  for (size_t c = 0; c < 3; ++c) {
    size_plane(codes[c], n);
    for (size_t i = 0; i < n; ++i) {
      const double code = display_code(beauty.rgba[c][i], DisplayEncoding::Srgb, 255.0);
      codes[c][i] = std::isfinite(code) ? uint8_t(code) : 0;
    }
  }
  write_display_png(file, beauty.width, beauty.height, codes);
}

} // namespace dsr
