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

// Reads every channel of `file` into its display window (pixels outside the data window are 0, as
// OpenEXR defines them). PFM's bottom-up rows come out top row first (OpenImageIO turns them); PNG
// colour is read as stored, not premultiplied. Every allocation is charged to `budget` first; an
// unreadable or truncated file is a dsr::Error naming it.
CompareImage read_compare_image(const std::filesystem::path &file, MemoryBudget &budget);

} // namespace dsr
