#include "scene/image_decode.hpp"

#include <cstring>
#include <limits>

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

} // namespace

DecodedImage decode_image(const unsigned char *bytes, size_t size, const std::string &where) {
  const char *hint = format_hint(bytes, size);
  if (!hint) throw Error(where, "not a PNG or JPEG image");
  OIIO::Filesystem::IOMemReader reader(bytes, size);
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
  const int channels = spec.nchannels;
  std::vector<float> raw(size_t(spec.width) * size_t(spec.height) * size_t(channels));
  if (!in->read_image(0, 0, 0, channels, OIIO::TypeDesc::FLOAT, raw.data()))
    throw Error(where, "cannot decode image: " + in->geterror());
  DecodedImage out;
  out.width = spec.width;
  out.height = spec.height;
  out.texels.resize(size_t(spec.width) * size_t(spec.height));
  for (size_t i = 0; i < out.texels.size(); ++i) {
    const float *p = raw.data() + i * size_t(channels);
    switch (channels) {
    case 1: out.texels[i] = glm::vec4(p[0], p[0], p[0], 1.0f); break;
    case 2: out.texels[i] = glm::vec4(p[0], p[0], p[0], p[1]); break;
    case 3: out.texels[i] = glm::vec4(p[0], p[1], p[2], 1.0f); break;
    default: out.texels[i] = glm::vec4(p[0], p[1], p[2], p[3]); break;
    }
  }
  return out;
}

} // namespace dsr
