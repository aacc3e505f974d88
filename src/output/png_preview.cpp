#include <algorithm>
#include <cmath>

#include "dsr/error.hpp"
#include "dsr/output.hpp"
#include "dsr/texture.hpp"
#include "image_io/image_io.hpp"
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
  const std::vector<unsigned char> png = image_io("writing the PNG " + file.string())
                                             .encode_png(beauty.width, beauty.height, 3, rgb.data(), file.string());
  write_atomically(file, [&](const std::filesystem::path &tmp) {
    write_file_bytes(tmp, std::string_view(reinterpret_cast<const char *>(png.data()), png.size()), file);
  });
}

} // namespace dsr
