// Texture decoding and sampling: the exact sRGB curve, mip chains, wrap modes, Vulkan LOD.
#include <cmath>

#include <gtest/gtest.h>

#include "dsr/texture.hpp"

namespace dsr {
namespace {

TEST(Texture, SrgbIsThePiecewiseCurveNotAGamma) {
  EXPECT_DOUBLE_EQ(srgb_to_linear(0.0), 0.0);
  EXPECT_DOUBLE_EQ(srgb_to_linear(1.0), 1.0);
  EXPECT_NEAR(srgb_to_linear(0.04045), 0.04045 / 12.92, 1e-12); // the linear segment
  EXPECT_NEAR(srgb_to_linear(0.5), 0.21404114048223255, 1e-12); // 2.2 gamma would give 0.2176
  for (double c = 0.0; c <= 1.0; c += 1.0 / 64)
    EXPECT_NEAR(linear_to_srgb(srgb_to_linear(c)), c, 1e-12);
  // The 8-bit table path of the mip builder equals the closed form.
  std::vector<glm::vec4> texels;
  for (int i = 0; i < 256; ++i)
    texels.emplace_back(float(i) / 255.0f, 0.0f, 0.0f, 1.0f);
  const MipChain chain = build_mip_chain(256, 1, texels, true, true);
  for (int i = 0; i < 256; ++i)
    EXPECT_EQ(chain.levels[0].texels[size_t(i)].r, float(srgb_to_linear(double(i) / 255.0))) << i;
}

TEST(Texture, MipChainSizesAndBoxFilter) {
  std::vector<glm::vec4> texels(5 * 3, glm::vec4(0.0f));
  for (size_t i = 0; i < texels.size(); ++i)
    texels[i] = glm::vec4(float(i));
  const MipChain chain = build_mip_chain(5, 3, texels, false);
  ASSERT_EQ(chain.levels.size(), 3u); // 5x3, 2x1, 1x1
  EXPECT_EQ(chain.levels[1].width, 2);
  EXPECT_EQ(chain.levels[1].height, 1);
  EXPECT_EQ(chain.levels[2].width, 1);
  // Level 1 texel 0 averages texels (0,0), (1,0), (0,1), (1,1) = 0, 1, 5, 6.
  EXPECT_FLOAT_EQ(chain.levels[1].texels[0].r, 3.0f);
}

MipChain ramp(int w) {
  std::vector<glm::vec4> texels;
  for (int i = 0; i < w; ++i)
    texels.emplace_back(float(i));
  return build_mip_chain(w, 1, texels, false);
}

TEST(Texture, WrapModesFollowTheSpecification) {
  const MipChain chain = ramp(4);
  Sampler s;
  s.mag = Filter::Nearest;
  s.min = Filter::Nearest;
  const UvDerivatives none;
  auto at = [&](float u, Wrap w) {
    s.wrap_s = w;
    return sample_texture(chain, s, {u, 0.5f}, none).r;
  };
  EXPECT_EQ(at(0.1f, Wrap::Repeat), 0.0f);
  EXPECT_EQ(at(1.1f, Wrap::Repeat), 0.0f);
  EXPECT_EQ(at(-0.1f, Wrap::Repeat), 3.0f);
  EXPECT_EQ(at(1.1f, Wrap::MirroredRepeat), 3.0f);
  EXPECT_EQ(at(1.9f, Wrap::MirroredRepeat), 0.0f);
  EXPECT_EQ(at(-0.1f, Wrap::MirroredRepeat), 0.0f);
  EXPECT_EQ(at(-5.0f, Wrap::ClampToEdge), 0.0f);
  EXPECT_EQ(at(7.0f, Wrap::ClampToEdge), 3.0f);
  EXPECT_EQ(at(1e30f, Wrap::Repeat), 0.0f); // huge coordinates do not overflow the texel index
  // Bilinear: halfway between texel centres 1 and 2.
  s.mag = Filter::Linear;
  s.wrap_s = Wrap::ClampToEdge;
  EXPECT_FLOAT_EQ(sample_texture(chain, s, {0.5f, 0.5f}, none).r, 1.5f);
}

TEST(Texture, LevelOfDetailIsLog2OfTheLongerDerivative) {
  const MipChain chain = ramp(64);
  // 4 texels per pixel along x: lambda = 2, trilinear samples level 2 exactly.
  const UvDerivatives d{{4.0f / 64.0f, 0.0f}, {0.0f, 1.0f / 64.0f}};
  EXPECT_FLOAT_EQ(texture_lod(chain, d), 2.0f);
  Sampler s;
  s.wrap_s = Wrap::ClampToEdge;
  const float u = (5.5f * 4.0f) / 64.0f; // the centre of level-2 texel 5
  EXPECT_FLOAT_EQ(sample_texture(chain, s, {u, 0.5f}, d).r, chain.levels[2].texels[5].r);
  // Between levels 2 and 3 at lambda 2.5: halfway blend.
  const UvDerivatives d25{{std::exp2(2.5f) / 64.0f, 0.0f}, {0.0f, 0.0f}};
  s.min = Filter::LinearMipmapLinear;
  const float a = sample_texture(chain, s, {u, 0.5f}, d).r;
  Sampler nearest_level = s;
  nearest_level.min = Filter::LinearMipmapNearest;
  const float b = sample_texture(chain, nearest_level, {u, 0.5f}, {{8.0f / 64.0f, 0.0f}, {}}).r;
  EXPECT_NEAR(sample_texture(chain, s, {u, 0.5f}, d25).r, 0.5f * (a + b), 1e-4f);
}

} // namespace
} // namespace dsr
