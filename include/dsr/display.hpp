// Display encodings: how a linear value becomes the code a display-referred image stores. One
// home for compare (which measures in code values), post (which writes the display image) and
// the PNG preview.
#pragma once

#include <cstdint>

namespace dsr {

// Linear: values as stored. Srgb: the sRGB transfer function (IEC 61966-2-1). Gamma22: c^(1/2.2),
// the display gamma of the Khronos glTF Sample Viewer and many engines.
enum class DisplayEncoding : uint8_t { Linear, Srgb, Gamma22 };

// c in [0, 1] encoded (unchanged for Linear).
double display_encode(double c, DisplayEncoding encoding);

// A linear value as a display code of `max_code` (255 for 8 bits): clamped to [0, 1], encoded,
// rounded to the nearest code (as a UNORM render target stores it). Non-finite values stay
// non-finite, for the caller to count.
double display_code(double linear, DisplayEncoding encoding, double max_code);

} // namespace dsr
