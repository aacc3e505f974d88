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

// Vulkan's nearest mip level: d = ceil(lambda + 1/2) - 1, so lambda exactly halfway between two
// levels takes the finer one (lambda 2.5 -> level 2), just past it the coarser (level 3).
TEST(Texture, NearestMipLevelRoundsAHalfDown) {
  const MipChain chain = ramp(64);
  Sampler s;
  s.wrap_s = Wrap::ClampToEdge;
  s.min = Filter::NearestMipmapNearest;
  const float u = 0.3f;
  const auto level_value = [&](int level) {
    const MipLevel &l = chain.levels[size_t(level)];
    return l.texels[size_t(std::floor(u * float(l.width)))].r;
  };
  ASSERT_NE(level_value(2), level_value(3));
  const UvDerivatives halfway{{std::exp2(2.5f) / 64.0f, 0.0f}, {0.0f, 0.0f}};
  ASSERT_EQ(texture_lod(chain, halfway), 2.5f);
  EXPECT_EQ(sample_texture(chain, s, {u, 0.5f}, halfway).r, level_value(2));
  const UvDerivatives past{{std::exp2(2.51f) / 64.0f, 0.0f}, {0.0f, 0.0f}};
  EXPECT_EQ(sample_texture(chain, s, {u, 0.5f}, past).r, level_value(3));
}

// Horizontal stripes: texel (x, y) = y % 2 on a 64 x 64 texture, constant along u.
MipChain stripes() {
  std::vector<glm::vec4> texels;
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x)
      texels.emplace_back(float(y % 2));
  return build_mip_chain(64, 64, texels, false);
}

TEST(Texture, AnisotropicFootprintFollowsTheExtension) {
  const MipChain chain = stripes();
  // A plane tilted along u: 8 texels per pixel along x, 1 along y.
  const UvDerivatives tilted{{8.0f / 64.0f, 0.0f}, {0.0f, 1.0f / 64.0f}};
  AnisotropicFootprint f = anisotropic_footprint(chain, tilted, 16);
  EXPECT_EQ(f.probes, 8);    // ceil(8 / 1)
  EXPECT_EQ(f.lambda, 0.0f); // log2(8 / 8)
  EXPECT_TRUE(f.major_is_x);
  f = anisotropic_footprint(chain, tilted, 4); // clamped to the maximum: lambda' = log2(8 / 4)
  EXPECT_EQ(f.probes, 4);
  EXPECT_EQ(f.lambda, 1.0f);
  // ceil of a non-integer ratio; the major axis along y.
  f = anisotropic_footprint(chain, {{0.0f, 1.5f / 64.0f}, {0.0f, 5.0f / 64.0f}}, 16);
  EXPECT_EQ(f.probes, 4); // ceil(5 / 1.5)
  EXPECT_FLOAT_EQ(f.lambda, std::log2(5.0f / 4.0f));
  EXPECT_FALSE(f.major_is_x);
  // Isotropic and degenerate footprints: one probe.
  EXPECT_EQ(anisotropic_footprint(chain, {{2.0f / 64.0f, 0.0f}, {0.0f, 2.0f / 64.0f}}, 16).probes, 1);
  EXPECT_EQ(anisotropic_footprint(chain, {}, 16).probes, 1);
  EXPECT_EQ(anisotropic_footprint(chain, {{8.0f / 64.0f, 0.0f}, {}}, 16).probes, 16); // Pmin = 0
  EXPECT_EQ(anisotropic_footprint(chain, tilted, 1).probes, 1);
}

TEST(Texture, AnisotropicFilteringKeepsTheDetailAcrossTheMajorAxis) {
  const MipChain chain = stripes();
  Sampler s; // LINEAR_MIPMAP_LINEAR, repeat
  const UvDerivatives tilted{{8.0f / 64.0f, 0.0f}, {0.0f, 1.0f / 64.0f}};
  const glm::vec2 on_row_5(0.5f, 5.5f / 64.0f), on_row_6(0.5f, 6.5f / 64.0f); // texel-row centres
  // Isotropic: lambda = log2 8 = 3, where the stripes have averaged to 1/2.
  EXPECT_FLOAT_EQ(sample_texture(chain, s, on_row_5, tilted).r, 0.5f);
  // 8 probes at level 0 along u, where the texture is constant: the stripe's own value.
  EXPECT_FLOAT_EQ(sample_texture(chain, s, on_row_5, tilted, 16).r, 1.0f);
  EXPECT_FLOAT_EQ(sample_texture(chain, s, on_row_6, tilted, 16).r, 0.0f);
  // Clamped to 2 probes: lambda' = log2(8 / 2) = 2, stripes averaged again.
  EXPECT_FLOAT_EQ(sample_texture(chain, s, on_row_5, tilted, 2).r, 0.5f);
  // The probes lie at u + ddx (i / (N + 1) - 1/2), i = 1..N: on a ramp along u (bilinear at
  // level 0) their mean is the ramp at u; with clamping at the edge it is the mean of the clamped
  // probes, computed here by hand.
  const MipChain r = ramp(64);
  Sampler clamp = s;
  clamp.wrap_s = Wrap::ClampToEdge;
  const UvDerivatives along_u{{8.0f / 64.0f, 0.0f}, {0.0f, 1.0f}}; // 8 x 1 texels: N = 8
  EXPECT_NEAR(sample_texture(r, clamp, {20.5f / 64.0f, 0.5f}, along_u, 16).r, 20.0f, 1e-4f);
  float expected = 0.0f;
  for (int i = 1; i <= 8; ++i) {
    const float u_texels = 1.0f + 8.0f * (float(i) / 9.0f - 0.5f); // texel-space u of probe i
    expected += std::clamp(u_texels - 0.5f, 0.0f, 63.0f);          // bilinear ramp, clamped at the edge
  }
  EXPECT_NEAR(sample_texture(r, clamp, {1.0f / 64.0f, 0.5f}, along_u, 16).r, expected / 8.0f, 1e-4f);
}

} // namespace
} // namespace dsr
