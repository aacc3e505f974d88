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
    const ImageWindows w{
        data.min.x,    data.min.y,    data.max.x - data.min.x + 1,       data.max.y - data.min.y + 1,
        display.min.x, display.min.y, display.max.x - display.min.x + 1, display.max.y - display.min.y + 1};
    const std::vector<ExrChannel> exr_channels = channels_in_oiio_order(header.channels());
    std::vector<ImageChannel> channels(exr_channels.size());
    for (size_t c = 0; c < channels.size(); ++c) {
      channels[c].name = exr_channels[c].name;
      channels[c].integer_id = exr_channels[c].type == Imf::UINT; // dsr's id.*: kept exactly
    }
    const int strip_rows = header.hasTileDescription() ? w.height : std::max(1, std::min(w.height, kCompareStripRows));
    CompareImage img = allocate_compare_image(file, w, std::move(channels), strip_rows, budget);
    // One strip per channel: float bits or ids.
    std::vector<std::vector<uint32_t>> strips(img.channels.size(),
                                              std::vector<uint32_t>(size_t(strip_rows) * size_t(w.width)));
    for (int y0 = w.y; y0 < w.y + w.height; y0 += strip_rows) {
      const int y1 = std::min(w.y + w.height, y0 + strip_rows);
      Imf::FrameBuffer frame;
      for (size_t c = 0; c < strips.size(); ++c) {
        // The slice's origin is pixel (0, 0) of the data window's coordinates, strip-relative in y.
        char *base =
            reinterpret_cast<char *>(strips[c].data()) - (ptrdiff_t(w.x) + ptrdiff_t(y0) * ptrdiff_t(w.width)) * 4;
        frame.insert(img.channels[c].name,
                     Imf::Slice(img.channels[c].integer_id ? Imf::UINT : Imf::FLOAT, base, 4, 4 * size_t(w.width)));
      }
      in.setFrameBuffer(frame);
      in.readPixels(y0, y1 - 1);
      for (size_t c = 0; c < strips.size(); ++c) {
        ImageChannel &ch = img.channels[c];
        const std::vector<uint32_t> &strip = strips[c];
        if (ch.integer_id)
          place_strip(img, w, y0, y1, [&](size_t from, size_t to) {
            ch.ids[to] = strip[from];
            ch.values[to] = float(strip[from]) * kUintToUnit;
          });
        else
          place_strip(img, w, y0, y1, [&](size_t from, size_t to) { std::memcpy(&ch.values[to], &strip[from], 4); });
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
