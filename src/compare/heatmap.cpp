#include "dsr/compare.hpp"
#include "dsr/error.hpp"
#include "dsr/output.hpp"
#include "image_io/image_io.hpp"
#include "output/atomic_file.hpp"

namespace dsr {

void write_heatmap(const std::filesystem::path &file, const CompareReport &report, HeatmapScale scale) {
  const std::string ext = file.extension().string();
  if (ext == ".exr") { // the error itself, one float channel
    write_exr_channels(file, report.width, report.height, {{"error", report.error.data()}});
    return;
  }
  if (ext != ".png") throw Error(file.string(), "a heat map is .png or .exr");
  const std::vector<unsigned char> png =
      image_io("writing the heat map " + file.string()).encode_heatmap_png(report, scale, file.string());
  write_atomically(file, [&](const std::filesystem::path &tmp) {
    write_file_bytes(tmp, std::string_view(reinterpret_cast<const char *>(png.data()), png.size()), file);
  });
}

} // namespace dsr
