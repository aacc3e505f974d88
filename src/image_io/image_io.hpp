// The image work that needs OpenImageIO — decoding PNG and JPEG textures, encoding PNGs, reading
// compare's inputs that are not OpenEXR, drawing the heat map's legend — lives in a module of its own,
// libdsr_image_io.so, opened on first use. Debian's OpenImageIO links ffmpeg, OpenCV, GStreamer
// and more: loading it costs 0.3-0.5 s of start-up, which a render of an untextured scene to EXR
// does not need (bench/README.md, start-up).
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include "compare/compare_image.hpp"
#include "dsr/compare.hpp"
#include "limits/memory_budget.hpp"
#include "scene/image_decode.hpp"

namespace dsr {

// What the module provides. Its functions report through dsr::Error, like the rest of dsr.
struct ImageIoModule {
  int abi; // kImageIoAbi: a module built from other sources is refused
  // The PNG or JPEG `bytes` (`hint` "image.png" or "image.jpg") decoded as stored, unassociated
  // alpha; the texels are charged to `budget` before they are allocated.
  DecodedImage (*decode)(const unsigned char *bytes, size_t size, const char *hint, const std::string &where,
                         MemoryBudget &budget);
  // 8-bit pixels, `channels` per pixel, row after row, encoded as a PNG in memory.
  std::vector<unsigned char> (*encode_png)(int width, int height, int channels, const unsigned char *pixels,
                                           const std::string &where);
  // The heat map of `report` with its colour bar and legend, encoded as a PNG in memory.
  std::vector<unsigned char> (*encode_heatmap_png)(const CompareReport &report, HeatmapScale scale,
                                                   const std::string &where);
  // Any image OpenImageIO reads (compare's inputs that are not OpenEXR), channels by name.
  CompareImage (*read_image)(const std::filesystem::path &file, MemoryBudget &budget);
  // The file decodes in full (dsr batch's check that an earlier run finished a PNG).
  bool (*decodes_fully)(const std::filesystem::path &file);
};

inline constexpr int kImageIoAbi = 1;
inline constexpr const char *kImageIoModuleFile = "libdsr_image_io.so";

// The module, opened on the first call (DSR_IMAGE_IO_MODULE names its file, else the loader's
// search path finds it: the build tree's and the install's lib/dsr are on dsr's run path).
// dsr::Error names what needed it and why it could not be opened.
const ImageIoModule &image_io(const std::string &needed_for);
// Whether this process has opened the module (dsr --stats records it).
bool image_io_loaded();

} // namespace dsr
