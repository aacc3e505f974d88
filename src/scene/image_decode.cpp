#include "scene/image_decode.hpp"

#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include "dsr/error.hpp"

namespace dsr {
namespace {

// Decoding more than this many texels is refused: a hostile header must not make dsr allocate
// without bound (16384 x 16384 is the largest texture a GPU commonly accepts).
constexpr int64_t kMaxTexels = int64_t(16384) * 16384;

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
  OIIO::Filesystem::IOMemReader reader(stripped.data(), stripped.size());
  OIIO::ImageSpec config;
  // glTF colors are straight (unassociated) alpha; OIIO would premultiply PNGs otherwise.
  config.attribute("oiio:UnassociatedAlpha", 1);
  void *proxy = &reader;
  config.attribute("oiio:ioproxy", OIIO::TypeDesc::PTR, &proxy);
  auto in = OIIO::ImageInput::open(hint, &config);
  if (!in) throw Error(where, "cannot decode image: " + OIIO::geterror());
  const OIIO::ImageSpec &spec = in->spec();
  if (spec.width <= 0 || spec.height <= 0 || int64_t(spec.width) * spec.height > kMaxTexels)
    throw Error(where, "image size " + std::to_string(spec.width) + "x" + std::to_string(spec.height) +
                           " is empty or larger than 16384x16384");
  const uint64_t texels = uint64_t(spec.width) * uint64_t(spec.height);
  budget.charge(texels * sizeof(glm::vec4) * 4 / 3, where,
                "a " + std::to_string(spec.width) + "x" + std::to_string(spec.height) + " texture and its mip chain");
  const int channels = std::min(spec.nchannels, 4);
  DecodedImage out;
  out.width = spec.width;
  out.height = spec.height;
  out.eight_bit = spec.format == OIIO::TypeDesc::UINT8;
  out.texels.assign(size_t(spec.width) * size_t(spec.height), glm::vec4(0.0f, 0.0f, 0.0f, 1.0f));
  // Decode straight into the RGBA texels: `channels` floats per texel, 16 bytes apart.
  if (!in->read_image(0, 0, 0, channels, OIIO::TypeDesc::FLOAT, out.texels.data(), sizeof(glm::vec4)))
    throw Error(where, "cannot decode image: " + in->geterror());
  if (channels <= 2)
    for (glm::vec4 &t : out.texels)
      t = glm::vec4(t.r, t.r, t.r, channels == 2 ? t.g : 1.0f); // gray (+ alpha)
  return out;
}

} // namespace dsr
