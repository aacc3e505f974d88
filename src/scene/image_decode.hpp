// Image decoding for the glTF loader, with OpenImageIO (the one decoder dsr uses).
#pragma once

#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "limits/memory_budget.hpp"

namespace dsr {

struct DecodedImage {
  int width = 0, height = 0;
  std::vector<glm::vec4> texels; // as stored (no color-space conversion), alpha unassociated
  bool eight_bit = false;        // every value is k / 255 exactly
};

// Decodes PNG or JPEG bytes; throws dsr::Error(where, reason) when they are not a valid image.
// The texels and the mip chain built from them are charged to `budget` once the header gives the
// size, before anything is decoded.
DecodedImage decode_image(const unsigned char *bytes, size_t size, const std::string &where, MemoryBudget &budget);

} // namespace dsr
