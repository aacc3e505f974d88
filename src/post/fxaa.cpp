// FXAA 3.11 Quality (Lottes, NVIDIA, 2011) on a CPU, from the published description of
// FxaaPixelShader: the local contrast test, the edge's orientation from a 3 x 3 luma
// neighbourhood, the search along the edge in the preset's steps, and the bilinear fetch moved
// across the edge by the span's offset or the sub-pixel term. In texel units, rows down (+y is
// "south"), as the Direct3D shader addresses the texture.
#include <algorithm>
#include <cmath>

#include <tbb/parallel_for.h>

#include "dsr/post.hpp"
#include "post/texel_sampling.hpp"

namespace dsr {
namespace {

// FXAA's luma for linear RGB (the 3.11 header, "INTEGRATION - RGBL AND COLORSPACE").
float fxaa_luma(glm::vec3 c) { return std::sqrt(std::max(glm::dot(c, glm::vec3(0.299f, 0.587f, 0.114f)), 0.0f)); }

struct Texture {
  const RgbImage &image;
  const std::vector<float> &luma;
  ClampedTexels index{image.width, image.height};
  float at(int x, int y) const { return luma[index(x, y)]; }
  glm::vec3 rgb(int x, int y) const { return image.at(index(x, y)); }
  float luma_at(float u, float v) const {
    return bilinear(u, v, [&](int x, int y) { return at(x, y); });
  }
  glm::vec3 rgb_at(float u, float v) const {
    return bilinear(u, v, [&](int x, int y) { return rgb(x, y); });
  }
};

glm::vec3 fxaa_pixel(const Texture &tex, const FxaaStage &s, const std::vector<float> &steps, int px, int py) {
  const float lumaM = tex.at(px, py), lumaS = tex.at(px, py + 1), lumaE = tex.at(px + 1, py),
              lumaN0 = tex.at(px, py - 1), lumaW = tex.at(px - 1, py);
  const float rangeMax = std::max(std::max(lumaN0, lumaW), std::max(lumaE, std::max(lumaS, lumaM)));
  const float rangeMin = std::min(std::min(lumaN0, lumaW), std::min(lumaE, std::min(lumaS, lumaM)));
  const float range = rangeMax - rangeMin;
  if (range < std::max(s.edge_threshold_min, rangeMax * s.edge_threshold)) return tex.rgb(px, py);

  const float lumaNW = tex.at(px - 1, py - 1), lumaSE = tex.at(px + 1, py + 1), lumaNE = tex.at(px + 1, py - 1),
              lumaSW = tex.at(px - 1, py + 1);
  const float lumaNS = lumaN0 + lumaS, lumaWE = lumaW + lumaE;
  const float subpixRcpRange = 1.0f / range;
  const float subpixNSWE = lumaNS + lumaWE;
  const float edgeHorz1 = -2.0f * lumaM + lumaNS, edgeVert1 = -2.0f * lumaM + lumaWE;
  const float lumaNESE = lumaNE + lumaSE, lumaNWNE = lumaNW + lumaNE;
  const float edgeHorz2 = -2.0f * lumaE + lumaNESE, edgeVert2 = -2.0f * lumaN0 + lumaNWNE;
  const float lumaNWSW = lumaNW + lumaSW, lumaSWSE = lumaSW + lumaSE;
  const float edgeHorz4 = std::abs(edgeHorz1) * 2.0f + std::abs(edgeHorz2);
  const float edgeVert4 = std::abs(edgeVert1) * 2.0f + std::abs(edgeVert2);
  const float edgeHorz3 = -2.0f * lumaW + lumaNWSW, edgeVert3 = -2.0f * lumaS + lumaSWSE;
  const float edgeHorz = std::abs(edgeHorz3) + edgeHorz4, edgeVert = std::abs(edgeVert3) + edgeVert4;

  const float subpixNWSWNESE = lumaNWSW + lumaNESE;
  const bool horzSpan = edgeHorz >= edgeVert;
  float lengthSign = 1.0f; // one texel: rcpFrame in texel units
  const float subpixA = subpixNSWE * 2.0f + subpixNWSWNESE;
  const float lumaN = horzSpan ? lumaN0 : lumaW, lumaSm = horzSpan ? lumaS : lumaE;
  const float subpixB = subpixA * (1.0f / 12.0f) - lumaM;

  const float gradientN = lumaN - lumaM, gradientS = lumaSm - lumaM;
  float lumaNN = lumaN + lumaM;
  const float lumaSS = lumaSm + lumaM;
  const bool pairN = std::abs(gradientN) >= std::abs(gradientS);
  const float gradient = std::max(std::abs(gradientN), std::abs(gradientS));
  if (pairN) lengthSign = -lengthSign;
  const float subpixC = std::clamp(std::abs(subpixB) * subpixRcpRange, 0.0f, 1.0f);

  const float posMx = float(px) + 0.5f, posMy = float(py) + 0.5f;
  float posBx = posMx, posBy = posMy;
  const float offx = horzSpan ? 1.0f : 0.0f, offy = horzSpan ? 0.0f : 1.0f;
  if (!horzSpan) posBx += lengthSign * 0.5f;
  if (horzSpan) posBy += lengthSign * 0.5f;

  float posNx = posBx - offx * steps[0], posNy = posBy - offy * steps[0];
  float posPx = posBx + offx * steps[0], posPy = posBy + offy * steps[0];
  const float subpixD = -2.0f * subpixC + 3.0f;
  float lumaEndN = tex.luma_at(posNx, posNy);
  const float subpixE = subpixC * subpixC;
  float lumaEndP = tex.luma_at(posPx, posPy);

  if (!pairN) lumaNN = lumaSS;
  const float gradientScaled = gradient * 1.0f / 4.0f;
  const float lumaMM = lumaM - lumaNN * 0.5f;
  const float subpixF = subpixD * subpixE;
  const bool lumaMLTZero = lumaMM < 0.0f;

  lumaEndN -= lumaNN * 0.5f;
  lumaEndP -= lumaNN * 0.5f;
  bool doneN = std::abs(lumaEndN) >= gradientScaled, doneP = std::abs(lumaEndP) >= gradientScaled;
  if (!doneN) posNx -= offx * steps[1], posNy -= offy * steps[1];
  if (!doneP) posPx += offx * steps[1], posPy += offy * steps[1];
  for (size_t k = 2; k < steps.size() && !(doneN && doneP); ++k) {
    if (!doneN) lumaEndN = tex.luma_at(posNx, posNy) - lumaNN * 0.5f;
    if (!doneP) lumaEndP = tex.luma_at(posPx, posPy) - lumaNN * 0.5f;
    doneN = std::abs(lumaEndN) >= gradientScaled;
    doneP = std::abs(lumaEndP) >= gradientScaled;
    if (!doneN) posNx -= offx * steps[k], posNy -= offy * steps[k];
    if (!doneP) posPx += offx * steps[k], posPy += offy * steps[k];
  }

  const float dstN = horzSpan ? posMx - posNx : posMy - posNy;
  const float dstP = horzSpan ? posPx - posMx : posPy - posMy;
  const bool goodSpanN = (lumaEndN < 0.0f) != lumaMLTZero, goodSpanP = (lumaEndP < 0.0f) != lumaMLTZero;
  const float spanLengthRcp = 1.0f / (dstP + dstN);
  const bool directionN = dstN < dstP;
  const float dst = std::min(dstN, dstP);
  const bool goodSpan = directionN ? goodSpanN : goodSpanP;
  const float subpixG = subpixF * subpixF;
  const float pixelOffset = dst * -spanLengthRcp + 0.5f;
  const float subpixH = subpixG * s.subpix;
  const float pixelOffsetSubpix = std::max(goodSpan ? pixelOffset : 0.0f, subpixH);
  float u = posMx, v = posMy;
  if (!horzSpan) u += pixelOffsetSubpix * lengthSign;
  if (horzSpan) v += pixelOffsetSubpix * lengthSign;
  return tex.rgb_at(u, v);
}

} // namespace

std::vector<float> fxaa_steps(int preset) {
  switch (preset) { // FXAA_QUALITY__P0...P11 of Fxaa3_11.h
  case 10: return {1.5f, 3.0f, 12.0f};
  case 11: return {1.0f, 1.5f, 3.0f, 12.0f};
  case 12: return {1.0f, 1.5f, 2.0f, 4.0f, 12.0f};
  case 13: return {1.0f, 1.5f, 2.0f, 2.0f, 4.0f, 12.0f};
  case 14: return {1.0f, 1.5f, 2.0f, 2.0f, 2.0f, 4.0f, 12.0f};
  case 15: return {1.0f, 1.5f, 2.0f, 2.0f, 2.0f, 2.0f, 4.0f, 12.0f};
  case 20: return {1.5f, 2.0f, 8.0f};
  case 21: return {1.0f, 1.5f, 2.0f, 8.0f};
  case 22: return {1.0f, 1.5f, 2.0f, 2.0f, 8.0f};
  case 23: return {1.0f, 1.5f, 2.0f, 2.0f, 2.0f, 8.0f};
  case 24: return {1.0f, 1.5f, 2.0f, 2.0f, 2.0f, 3.0f, 8.0f};
  case 25: return {1.0f, 1.5f, 2.0f, 2.0f, 2.0f, 2.0f, 4.0f, 8.0f};
  case 26: return {1.0f, 1.5f, 2.0f, 2.0f, 2.0f, 2.0f, 2.0f, 4.0f, 8.0f};
  case 27: return {1.0f, 1.5f, 2.0f, 2.0f, 2.0f, 2.0f, 2.0f, 2.0f, 4.0f, 8.0f};
  case 28: return {1.0f, 1.5f, 2.0f, 2.0f, 2.0f, 2.0f, 2.0f, 2.0f, 2.0f, 4.0f, 8.0f};
  case 29: return {1.0f, 1.5f, 2.0f, 2.0f, 2.0f, 2.0f, 2.0f, 2.0f, 2.0f, 2.0f, 4.0f, 8.0f};
  case 39: return {1.0f, 1.0f, 1.0f, 1.0f, 1.0f, 1.5f, 2.0f, 2.0f, 2.0f, 2.0f, 4.0f, 8.0f};
  default: return {};
  }
}

RgbImage fxaa(const FxaaStage &s, const RgbImage &image) {
  const std::vector<float> steps = fxaa_steps(s.preset);
  const size_t n = size_t(image.width) * size_t(image.height);
  std::vector<float> luma(n);
  for (size_t i = 0; i < n; ++i)
    luma[i] = fxaa_luma(image.at(i));
  RgbImage out;
  out.width = image.width;
  out.height = image.height;
  for (Plane<float> &p : out.rgb)
    size_plane(p, n);
  const Texture tex{image, luma};
  tbb::parallel_for(0, image.height, [&](int y) {
    for (int x = 0; x < image.width; ++x)
      out.set(size_t(y) * size_t(image.width) + size_t(x), fxaa_pixel(tex, s, steps, x, y));
  });
  return out;
}

} // namespace dsr
