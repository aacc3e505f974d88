#include "compare/compare_image.hpp"

#include <algorithm>
#include <fstream>

#include <OpenImageIO/imageio.h>

#include "dsr/error.hpp"

namespace dsr {

int CompareImage::find(const std::string &name) const {
  for (size_t c = 0; c < channels.size(); ++c)
    if (channels[c].name == name) return int(c);
  return -1;
}

namespace {

// OpenEXR allocates each header attribute at the size its header declares before reading it:
// a 4 kB file that declares a 2 GB attribute makes it allocate 2 GB. The headers are walked here
// first (OpenEXR file layout: magic, version, then per part attributes "name\0type\0" + int32
// size + value up to an empty name) and a size beyond the end of the file is refused.
void check_exr_headers(const std::filesystem::path &file) {
  std::ifstream in(file, std::ios::binary);
  const uint64_t file_size = std::filesystem::file_size(file);
  uint32_t magic = 0, version = 0;
  in.read(reinterpret_cast<char *>(&magic), 4).read(reinterpret_cast<char *>(&version), 4);
  if (!in || magic != 20000630u) return; // not OpenEXR: OpenImageIO says what it is
  const bool multipart = version & 0x1000;
  auto read_name = [&](std::string &name) {
    name.clear();
    for (char c; in.get(c) && c != '\0';)
      if (name.size() < 256) name.push_back(c);
    return bool(in);
  };
  for (std::string name, type;;) {
    if (!read_name(name)) return; // truncated: OpenEXR reports it
    if (name.empty()) {
      if (!multipart || in.peek() == 0) return; // end of the (last) header
      continue;
    }
    int32_t size = 0;
    if (!read_name(type) || !in.read(reinterpret_cast<char *>(&size), 4)) return;
    const uint64_t at = uint64_t(in.tellg());
    if (size < 0 || uint64_t(size) > file_size - std::min(at, file_size))
      throw Error(file.string(), "header attribute '" + name + "' declares " + std::to_string(size) +
                                     " bytes, more than the file holds after it");
    in.seekg(size, std::ios::cur);
  }
}

constexpr int kStripRows = 16; // rows of a scanline file read at a time (a ZIP chunk of OpenEXR)

int code_bits_of(const OIIO::ImageSpec &spec, int c) {
  switch (spec.channelformat(c).basetype) {
  case OIIO::TypeDesc::UINT8:
  case OIIO::TypeDesc::INT8: return 8;
  case OIIO::TypeDesc::UINT16:
  case OIIO::TypeDesc::INT16: return 16;
  default: return 0;
  }
}

} // namespace

CompareImage read_compare_image(const std::filesystem::path &file, MemoryBudget &budget) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec))
    throw Error(file.string(), std::filesystem::exists(file, ec) ? "is not a regular file" : "does not exist");
  check_exr_headers(file);
  OIIO::ImageSpec config;
  config.attribute("oiio:UnassociatedAlpha", 1); // PNG's colour as stored, not multiplied by its alpha
  auto in = OIIO::ImageInput::open(file.string(), &config);
  if (!in) throw Error(file.string(), "cannot read: " + OIIO::geterror());
  const OIIO::ImageSpec spec = in->spec();
  const int nch = spec.nchannels;
  if (spec.width <= 0 || spec.height <= 0 || nch <= 0)
    throw Error(file.string(), "has no pixels (" + std::to_string(spec.width) + "x" + std::to_string(spec.height) +
                                   ", " + std::to_string(nch) + " channels)");
  CompareImage img;
  img.file = file;
  const bool has_display = spec.full_width > 0 && spec.full_height > 0;
  img.width = has_display ? spec.full_width : spec.width;
  img.height = has_display ? spec.full_height : spec.height;
  const int origin_x = has_display ? spec.full_x : spec.x, origin_y = has_display ? spec.full_y : spec.y;

  const uint64_t plane_values = uint64_t(img.width) * uint64_t(img.height) * uint64_t(nch);
  const std::string what = "a " + std::to_string(spec.width) + "x" + std::to_string(spec.height) + " image of " +
                           std::to_string(nch) + " channels";
  const uint64_t file_bytes = std::filesystem::file_size(file);
  const uint64_t data_values = uint64_t(spec.width) * uint64_t(spec.height) * uint64_t(nch);
  if (data_values * sizeof(float) > file_bytes * kMaxImageExpansion + kExpansionAllowance)
    throw Error(file.string(), what + " cannot come from a file of " + format_bytes(file_bytes) +
                                   ": the header claims more pixels than the file can hold");
  // Scanline files are read in strips of rows, tiled ones whole (OpenImageIO reads tiles by
  // read_image): the pixels are held once, in planes, plus one strip.
  const bool tiled = spec.tile_width > 0;
  const int strip_rows = tiled ? spec.height : std::max(1, std::min(spec.height, kStripRows));
  budget.charge((plane_values + uint64_t(strip_rows) * uint64_t(spec.width) * uint64_t(nch)) * sizeof(float),
                file.string(), what);

  // Where the data window lies in the display window.
  const int dx = spec.x - origin_x, dy = spec.y - origin_y;
  const size_t W = size_t(img.width);
  img.channels.resize(size_t(nch));
  for (int c = 0; c < nch; ++c) {
    ImageChannel &ch = img.channels[size_t(c)];
    ch.name = spec.channel_name(c);
    ch.code_bits = code_bits_of(spec, c);
    ch.integer_id = spec.channelformat(c).basetype == OIIO::TypeDesc::UINT32; // dsr's id.*: kept exactly
    ch.values.assign(W * size_t(img.height), 0.0f);
    if (ch.integer_id) {
      budget.charge(uint64_t(W) * uint64_t(img.height) * 4, file.string(), "channel " + ch.name);
      ch.ids.assign(W * size_t(img.height), 0xFFFFFFFFu);
    }
  }
  std::vector<float> strip(size_t(strip_rows) * size_t(spec.width) * size_t(nch));
  std::vector<uint32_t> id_strip(size_t(strip_rows) * size_t(spec.width));
  for (int y0 = spec.y; y0 < spec.y + spec.height; y0 += strip_rows) {
    const int y1 = std::min(spec.y + spec.height, y0 + strip_rows);
    const bool read = tiled ? in->read_image(0, 0, 0, nch, OIIO::TypeDesc::FLOAT, strip.data())
                            : in->read_scanlines(0, 0, y0, y1, 0, 0, nch, OIIO::TypeDesc::FLOAT, strip.data());
    if (!read) throw Error(file.string(), "cannot read pixels: " + in->geterror());
    // The strip's rows and columns that fall inside the display window.
    auto place = [&](auto &&store) {
      for (int y = y0; y < y1; ++y) {
        const int py = y - spec.y + dy;
        if (py < 0 || py >= img.height) continue;
        for (int x = 0; x < spec.width; ++x) {
          const int px = x + dx;
          if (px < 0 || px >= img.width) continue;
          store(size_t(y - y0) * size_t(spec.width) + size_t(x), size_t(py) * W + size_t(px));
        }
      }
    };
    for (int c = 0; c < nch; ++c) {
      ImageChannel &ch = img.channels[size_t(c)];
      place([&](size_t from, size_t to) { ch.values[to] = strip[from * size_t(nch) + size_t(c)]; });
      if (!ch.integer_id) continue;
      const bool ids = tiled ? in->read_image(0, 0, c, c + 1, OIIO::TypeDesc::UINT32, id_strip.data())
                             : in->read_scanlines(0, 0, y0, y1, 0, c, c + 1, OIIO::TypeDesc::UINT32, id_strip.data());
      if (!ids) throw Error(file.string(), "cannot read channel " + ch.name + ": " + in->geterror());
      place([&](size_t from, size_t to) { ch.ids[to] = id_strip[from]; });
    }
  }
  return img;
}

} // namespace dsr
