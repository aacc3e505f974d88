// Texture sampling with glTF sampler state, level of detail per the Vulkan specification
// (§16 "Texel Filtering": rho = max of the two screen-space derivative lengths in texels,
// lambda = log2 rho), mip chains made with a 2x2 box filter in linear space (docs/design.md §4).
#pragma once

#include <glm/glm.hpp>

#include "dsr/scene.hpp"

namespace dsr {

// The exact piecewise sRGB electro-optical transfer function (IEC 61966-2-1), not a 2.2 gamma.
double srgb_to_linear(double encoded);
double linear_to_srgb(double linear);

// Level 0 is `texels` (decoded to linear when `srgb`; alpha is always linear). Level sizes are
// floor(size / 2) down to 1 x 1; each texel averages the 2x2 texels above it (an odd last row or
// column is left out, as a plain box filter does).
// `eight_bit` says every value is k / 255 exactly, which lets the sRGB decode use a table.
MipChain build_mip_chain(int width, int height, std::vector<glm::vec4> texels, bool srgb, bool eight_bit = false);

// Texture-space derivatives of the texture coordinate with respect to window x and y.
struct UvDerivatives {
  glm::vec2 ddx{0.0f};
  glm::vec2 ddy{0.0f};
};

float texture_lod(const MipChain &chain, const UvDerivatives &d);

// Anisotropic filtering as EXT_texture_filter_anisotropic specifies it: the footprint's axes
// Px = |d(uv)/dx|, Py = |d(uv)/dy| in texels, N = min(ceil(Pmax / Pmin), max_anisotropy) probes
// at lambda' = log2(Pmax / N). With max_anisotropy 1 (or Pmax = 0) it is one probe at log2 Pmax.
struct AnisotropicFootprint {
  int probes = 1;
  float lambda = 0.0f;
  bool major_is_x = false; // Px > Py: the probes run along window x
};
AnisotropicFootprint anisotropic_footprint(const MipChain &chain, const UvDerivatives &d, int max_anisotropy);

// Filtered RGBA at uv (glTF convention: (0,0) is the image's top-left corner). max_anisotropy 1 is
// isotropic (lambda = log2 of the longer axis, Vulkan's rho); above 1, the mean of the
// footprint's probes along its major axis, each filtered at lambda'.
glm::vec4 sample_texture(const MipChain &chain, const Sampler &sampler, glm::vec2 uv, const UvDerivatives &d,
                         int max_anisotropy = 1);

} // namespace dsr
