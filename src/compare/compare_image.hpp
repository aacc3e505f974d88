// An image as dsr compare reads it: one plane per channel over the display window, whatever the
// file format (OpenEXR files with OpenEXR, the others with OpenImageIO, in its module), with each
// channel's storage type kept so that display-encoded integers are never mistaken for linear values.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "limits/memory_budget.hpp"

namespace dsr {

struct ImageChannel {
  std::string name;
  bool integer_id = false;   // 32-bit unsigned (dsr's id.*): `ids` holds it exactly
  int code_bits = 0;         // 8 or 16 for a normalized integer channel (display code values), 0 for float
  std::vector<float> values; // normalized to [0, 1] for integer channels, as OpenImageIO reads them
  std::vector<uint32_t> ids; // integer_id only
  bool encoded = false;      // `values` already turned into display code values (compare)
};

struct CompareImage {
  std::filesystem::path file;
  int width = 0, height = 0; // the display window
  std::vector<ImageChannel> channels;

  // The channel's index, or -1.
  int find(const std::string &name) const;
};

// Where a file's pixels lie: its data window, and its display window (full_width <= 0: none, the
// data window is the image). The planes cover the display window.
struct ImageWindows {
  int x = 0, y = 0, width = 0, height = 0;
  int full_x = 0, full_y = 0, full_width = 0, full_height = 0;
  bool has_display() const { return full_width > 0 && full_height > 0; }
};

// Rows of a scanline file read at a time (a ZIP chunk of OpenEXR); tiled files are read whole.
inline constexpr int kCompareStripRows = 16;

// The image of `file` with every channel's plane allocated over the display window (0, and kNoHit
// ids, where the data window does not reach), after refusing a data window larger than the file
// can hold and charging `budget` for the planes and one strip of `strip_rows` rows of every
// channel. `channels` give each name, integer_id and code_bits. Both readers share it (the
// OpenEXR one here and OpenImageIO's in its module), so that they charge and lay out alike.
CompareImage allocate_compare_image(const std::filesystem::path &file, const ImageWindows &windows,
                                    std::vector<ImageChannel> channels, int strip_rows, MemoryBudget &budget);

// For rows [y0, y1) of the data window: store(index in the strip, index in the planes) for each
// pixel that falls inside the display window.
template <typename Store>
void place_strip(const CompareImage &image, const ImageWindows &w, int y0, int y1, Store &&store) {
  const int dx = w.x - (w.has_display() ? w.full_x : w.x), dy = w.y - (w.has_display() ? w.full_y : w.y);
  for (int y = y0; y < y1; ++y) {
    const int py = y - w.y + dy;
    if (py < 0 || py >= image.height) continue;
    for (int x = 0; x < w.width; ++x) {
      const int px = x + dx;
      if (px < 0 || px >= image.width) continue;
      store(size_t(y - y0) * size_t(w.width) + size_t(x), size_t(py) * size_t(image.width) + size_t(px));
    }
  }
}

// Reads every channel of `file` into its display window (pixels outside the data window are 0, as
// OpenEXR defines them). PFM's bottom-up rows come out top row first (OpenImageIO turns them); PNG
// colour is read as stored, not premultiplied. Every allocation is charged to `budget` first; an
// unreadable or truncated file is a dsr::Error naming it.
CompareImage read_compare_image(const std::filesystem::path &file, MemoryBudget &budget);

} // namespace dsr
