#include "compare/compare_image.hpp"

#include "dsr/error.hpp"
#include "image_io/image_io.hpp"

namespace dsr {

int CompareImage::find(const std::string &name) const {
  for (size_t c = 0; c < channels.size(); ++c)
    if (channels[c].name == name) return int(c);
  return -1;
}

CompareImage read_compare_image(const std::filesystem::path &file, MemoryBudget &budget) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec))
    throw Error(file.string(), std::filesystem::exists(file, ec) ? "is not a regular file" : "does not exist");
  return image_io("reading " + file.string()).read_image(file, budget);
}

} // namespace dsr
