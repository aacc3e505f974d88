#include <algorithm>

#include "compare/compare_image.hpp"
#include "dsr/error.hpp"

namespace dsr {

int CompareImage::find(const std::string &name) const {
  for (size_t c = 0; c < channels.size(); ++c)
    if (channels[c].name == name) return int(c);
  return -1;
}

CompareImage allocate_compare_image(const std::filesystem::path &file, const ImageWindows &w,
                                    std::vector<ImageChannel> channels, int strip_rows, MemoryBudget &budget) {
  const uint64_t nch = channels.size();
  if (w.width <= 0 || w.height <= 0 || nch == 0)
    throw Error(file.string(), "has no pixels (" + std::to_string(w.width) + "x" + std::to_string(w.height) + ", " +
                                   std::to_string(nch) + " channels)");
  CompareImage img;
  img.file = file;
  img.width = w.has_display() ? w.full_width : w.width;
  img.height = w.has_display() ? w.full_height : w.height;
  const std::string what = "a " + std::to_string(w.width) + "x" + std::to_string(w.height) + " image of " +
                           std::to_string(nch) + " channels";
  const uint64_t file_bytes = std::filesystem::file_size(file);
  const uint64_t data_values = uint64_t(w.width) * uint64_t(w.height) * nch;
  if (data_values * sizeof(float) > file_bytes * kMaxImageExpansion + kExpansionAllowance)
    throw Error(file.string(), what + " cannot come from a file of " + format_bytes(file_bytes) +
                                   ": the header claims more pixels than the file can hold");
  // The pixels are held once, in planes, plus one strip.
  const uint64_t plane = uint64_t(img.width) * uint64_t(img.height);
  budget.charge((plane * nch + uint64_t(strip_rows) * uint64_t(w.width) * nch) * sizeof(float), file.string(), what);
  img.channels = std::move(channels);
  for (ImageChannel &ch : img.channels) {
    ch.values.assign(plane, 0.0f);
    if (ch.integer_id) {
      budget.charge(plane * 4, file.string(), "channel " + ch.name);
      ch.ids.assign(plane, 0xFFFFFFFFu);
    }
  }
  return img;
}

} // namespace dsr
