#include <algorithm>
#include <cmath>

#include "dsr/display.hpp"
#include "dsr/texture.hpp"

namespace dsr {

// Khronos glTF Sample Viewer's display gamma.
constexpr double kDisplayGamma = 2.2;

double display_encode(double c, DisplayEncoding encoding) {
  switch (encoding) {
  case DisplayEncoding::Srgb: return linear_to_srgb(c);
  case DisplayEncoding::Gamma22: return std::pow(c, 1.0 / kDisplayGamma);
  case DisplayEncoding::Linear: break;
  }
  return c;
}

double display_code(double linear, DisplayEncoding encoding, double max_code) {
  if (!std::isfinite(linear)) return linear;
  return std::floor(display_encode(std::clamp(linear, 0.0, 1.0), encoding) * max_code + 0.5);
}

} // namespace dsr
