#include "compare/compare_image.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cstring>
#include <fstream>
#include <optional>
#include <string_view>

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>

#include "dsr/error.hpp"
#include "image_io/image_io.hpp"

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

// OpenEXR files are read here with OpenEXR itself (OpenImageIO is opened only for other formats):
// the same planes, channel order and values as OpenImageIO gives, which the Compare tests check
// file by file against the module. OpenImageIO presents an EXR part's channels sorted by layer
// (the name up to its last dot) and, within a layer, by a priority of suffixes, then by suffix
// (exrinput.cpp, query_channels); a layer with X and Y or Z is a position or normal, and its X, Y,
// Z come right after the colours.
constexpr std::array<std::string_view, 20> kSuffixPriority = {"R",    "Red",  "G",  "Green", "B",     "Blue", "Y",
                                                              "real", "imag", "A",  "Alpha", "AR",    "RA",   "AG",
                                                              "GA",   "AB",   "BA", "Z",     "Depth", "Zback"};
constexpr std::array<std::string_view, 21> kSuffixPriorityXyz = {"R",  "Red", "G",    "Green", "B",  "Blue",  "X",
                                                                 "Y",  "Z",   "real", "imag",  "A",  "Alpha", "AR",
                                                                 "RA", "AG",  "GA",   "AB",    "BA", "Depth", "Zback"};
constexpr int kNoPriority = 10000;
constexpr int kStripRows = 16; // rows of a scanline file read at a time (a ZIP chunk of OpenEXR)
// OpenImageIO reads a 32-bit unsigned channel as float normalized by its maximum, in float.
constexpr float kUintToUnit = 1.0f / 4294967295.0f;

bool same_letters(std::string_view a, std::string_view b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return std::tolower(static_cast<unsigned char>(x)) == std::tolower(static_cast<unsigned char>(y));
         });
}

struct ExrChannel {
  std::string name, layer, suffix; // layer keeps its trailing dot
  Imf::PixelType type;
  int priority = kNoPriority;
};

std::vector<ExrChannel> channels_in_oiio_order(const Imf::ChannelList &list) {
  std::vector<ExrChannel> channels;
  for (auto c = list.begin(); c != list.end(); ++c) {
    ExrChannel ch{c.name(), "", c.name(), c.channel().type};
    const size_t dot = ch.name.rfind('.');
    if (dot != std::string::npos) {
      ch.layer = ch.name.substr(0, dot + 1);
      ch.suffix = ch.name.substr(dot + 1);
    }
    channels.push_back(ch);
  }
  std::stable_sort(channels.begin(), channels.end(),
                   [](const ExrChannel &a, const ExrChannel &b) { return a.layer < b.layer; });
  for (auto begin = channels.begin(); begin != channels.end();) {
    auto end = std::find_if(begin, channels.end(), [&](const ExrChannel &c) { return c.layer != begin->layer; });
    const auto has = [&](std::string_view suffix) {
      return std::any_of(begin, end, [&](const ExrChannel &c) { return same_letters(c.suffix, suffix); });
    };
    const bool xyz = has("X") && (has("Y") || has("Z"));
    for (auto c = begin; c != end; ++c) {
      const auto priority = [&](const auto &list) {
        for (size_t i = 0; i < list.size(); ++i)
          if (same_letters(c->suffix, list[i])) return int(i);
        return kNoPriority;
      };
      c->priority = xyz ? priority(kSuffixPriorityXyz) : priority(kSuffixPriority);
    }
    std::sort(begin, end, [](const ExrChannel &a, const ExrChannel &b) {
      return a.priority != b.priority ? a.priority < b.priority : a.suffix < b.suffix;
    });
    begin = end;
  }
  return channels;
}

// Luminance-chroma files (Y, RY, BY) and subsampled channels are what OpenImageIO converts or
// refuses: they go to it.
bool plain_exr(const Imf::Header &header) {
  bool y = false, ry = false, by = false;
  for (auto c = header.channels().begin(); c != header.channels().end(); ++c) {
    if (c.channel().xSampling != 1 || c.channel().ySampling != 1) return false;
    const std::string name = c.name();
    y |= same_letters(name, "Y");
    ry |= same_letters(name, "RY");
    by |= same_letters(name, "BY");
  }
  return !(y && ry && by);
}

bool is_exr(const std::filesystem::path &file) {
  std::ifstream in(file, std::ios::binary);
  uint32_t magic = 0;
  in.read(reinterpret_cast<char *>(&magic), 4);
  return in && magic == 20000630u;
}

// The file's first part over its display window, or nothing when OpenImageIO should read it.
std::optional<CompareImage> read_exr(const std::filesystem::path &file, MemoryBudget &budget) {
  check_exr_headers(file);
  try {
    Imf::InputFile in(file.c_str());
    const Imf::Header &header = in.header();
    if (!plain_exr(header)) return std::nullopt;
    const Imath::Box2i data = header.dataWindow(), display = header.displayWindow();
    const int width = data.max.x - data.min.x + 1, height = data.max.y - data.min.y + 1;
    const std::vector<ExrChannel> channels = channels_in_oiio_order(header.channels());
    const int nch = int(channels.size());
    if (width <= 0 || height <= 0 || nch <= 0)
      throw Error(file.string(), "has no pixels (" + std::to_string(width) + "x" + std::to_string(height) + ", " +
                                     std::to_string(nch) + " channels)");
    CompareImage img;
    img.file = file;
    const int full_width = display.max.x - display.min.x + 1, full_height = display.max.y - display.min.y + 1;
    const bool has_display = full_width > 0 && full_height > 0;
    img.width = has_display ? full_width : width;
    img.height = has_display ? full_height : height;
    const int origin_x = has_display ? display.min.x : data.min.x, origin_y = has_display ? display.min.y : data.min.y;
    const uint64_t plane_values = uint64_t(img.width) * uint64_t(img.height) * uint64_t(nch);
    const std::string what =
        "a " + std::to_string(width) + "x" + std::to_string(height) + " image of " + std::to_string(nch) + " channels";
    const uint64_t file_bytes = std::filesystem::file_size(file);
    const uint64_t data_values = uint64_t(width) * uint64_t(height) * uint64_t(nch);
    if (data_values * sizeof(float) > file_bytes * kMaxImageExpansion + kExpansionAllowance)
      throw Error(file.string(), what + " cannot come from a file of " + format_bytes(file_bytes) +
                                     ": the header claims more pixels than the file can hold");
    // Scanline files are read in strips of rows, tiled ones whole: the pixels are held once, in
    // planes, plus one strip (as the OpenImageIO path charges them).
    const int strip_rows = header.hasTileDescription() ? height : std::max(1, std::min(height, kStripRows));
    budget.charge((plane_values + uint64_t(strip_rows) * uint64_t(width) * uint64_t(nch)) * sizeof(float),
                  file.string(), what);
    const int dx = data.min.x - origin_x, dy = data.min.y - origin_y;
    const size_t W = size_t(img.width), strip_size = size_t(strip_rows) * size_t(width);
    img.channels.resize(size_t(nch));
    std::vector<std::vector<uint32_t>> strips{size_t(nch)}; // float bits or ids, one channel each
    for (int c = 0; c < nch; ++c) {
      ImageChannel &ch = img.channels[size_t(c)];
      ch.name = channels[size_t(c)].name;
      ch.integer_id = channels[size_t(c)].type == Imf::UINT; // dsr's id.*: kept exactly
      ch.values.assign(W * size_t(img.height), 0.0f);
      if (ch.integer_id) {
        budget.charge(uint64_t(W) * uint64_t(img.height) * 4, file.string(), "channel " + ch.name);
        ch.ids.assign(W * size_t(img.height), 0xFFFFFFFFu);
      }
      strips[size_t(c)].resize(strip_size);
    }
    for (int y0 = data.min.y; y0 <= data.max.y; y0 += strip_rows) {
      const int y1 = std::min(data.max.y + 1, y0 + strip_rows);
      Imf::FrameBuffer frame;
      for (int c = 0; c < nch; ++c) {
        // The slice's origin is pixel (0, 0) of the data window's coordinates, strip-relative in y.
        char *base = reinterpret_cast<char *>(strips[size_t(c)].data()) -
                     (ptrdiff_t(data.min.x) + ptrdiff_t(y0) * ptrdiff_t(width)) * 4;
        frame.insert(channels[size_t(c)].name, Imf::Slice(img.channels[size_t(c)].integer_id ? Imf::UINT : Imf::FLOAT,
                                                          base, 4, 4 * size_t(width)));
      }
      in.setFrameBuffer(frame);
      in.readPixels(y0, y1 - 1);
      for (int c = 0; c < nch; ++c) {
        ImageChannel &ch = img.channels[size_t(c)];
        const std::vector<uint32_t> &strip = strips[size_t(c)];
        for (int y = y0; y < y1; ++y) {
          const int py = y - data.min.y + dy;
          if (py < 0 || py >= img.height) continue;
          for (int x = 0; x < width; ++x) {
            const int px = x + dx;
            if (px < 0 || px >= img.width) continue;
            const uint32_t v = strip[size_t(y - y0) * size_t(width) + size_t(x)];
            const size_t to = size_t(py) * W + size_t(px);
            if (ch.integer_id) {
              ch.ids[to] = v;
              ch.values[to] = float(v) * kUintToUnit;
            } else {
              std::memcpy(&ch.values[to], &v, 4);
            }
          }
        }
      }
    }
    return img;
  } catch (const Error &) {
    throw;
  } catch (const std::exception &e) {
    throw Error(file.string(), std::string("cannot read: ") + e.what());
  }
}

} // namespace

CompareImage read_compare_image(const std::filesystem::path &file, MemoryBudget &budget) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec))
    throw Error(file.string(), std::filesystem::exists(file, ec) ? "is not a regular file" : "does not exist");
  if (is_exr(file))
    if (std::optional<CompareImage> image = read_exr(file, budget)) return std::move(*image);
  return image_io("reading " + file.string()).read_image(file, budget);
}

} // namespace dsr
