#include "scene/image_decode.hpp"

#include <cstdint>
#include <cstring>
#include <vector>

#include "dsr/error.hpp"
#include "image_io/image_io.hpp"

namespace dsr {
namespace {

const char *format_hint(const unsigned char *bytes, size_t size) {
  if (size >= 8 && std::memcmp(bytes, "\x89PNG\r\n\x1a\n", 8) == 0) return "image.png";
  if (size >= 3 && bytes[0] == 0xFF && bytes[1] == 0xD8 && bytes[2] == 0xFF) return "image.jpg";
  return nullptr;
}

uint32_t big_endian(const unsigned char *p, int bytes) {
  uint32_t v = 0;
  for (int i = 0; i < bytes; ++i)
    v = v << 8 | p[i];
  return v;
}

// The image without its embedded ICC profile: PNG iCCP chunks, JPEG APP2 "ICC_PROFILE" segments.
// OpenImageIO 2.4 parses a profile as soon as it opens the file, and a malformed iCCP chunk makes
// it read past its buffer (heap-buffer-overflow in decode_icc_profile, found by fuzz_gltf). dsr
// never uses the profile: glTF fixes a texture's colour space by what it is used for. The walk
// stops at the first chunk that overruns the data and keeps the rest, for the decoder to refuse.
std::vector<unsigned char> without_icc_profile(const unsigned char *bytes, size_t size, bool png) {
  std::vector<unsigned char> out(bytes, bytes + (png ? 8 : 2));
  size_t at = out.size();
  while (at < size) {
    size_t length = 0; // of the whole chunk or segment
    bool icc = false;
    if (png && size - at >= 12) {
      length = size_t(big_endian(bytes + at, 4)) + 12;
      icc = std::memcmp(bytes + at + 4, "iCCP", 4) == 0;
    } else if (!png && size - at >= 4 && bytes[at] == 0xFF && bytes[at + 1] != 0xDA && bytes[at + 1] != 0xD9) {
      length = size_t(big_endian(bytes + at + 2, 2)) + 2;
      icc = bytes[at + 1] == 0xE2 && length >= 16 && size - at >= 16 &&
            std::memcmp(bytes + at + 4, "ICC_PROFILE", 12) == 0;
    }
    if (length == 0 || length > size - at) break; // image data, or a chunk the decoder will refuse
    if (!icc) out.insert(out.end(), bytes + at, bytes + at + length);
    at += length;
  }
  out.insert(out.end(), bytes + at, bytes + size);
  return out;
}

} // namespace

DecodedImage decode_image(const unsigned char *bytes, size_t size, const std::string &where, MemoryBudget &budget) {
  const char *hint = format_hint(bytes, size);
  if (!hint) throw Error(where, "not a PNG or JPEG image");
  const std::vector<unsigned char> stripped = without_icc_profile(bytes, size, hint[6] == 'p');
  return image_io("decoding the texture " + where).decode(stripped.data(), stripped.size(), hint, where, budget);
}

} // namespace dsr
