// The edge-detect blur of S.T.A.L.K.E.R.'s deferred renderer (Shishkovtsov, GPU Gems 2, 2005,
// §9.3.3): anti-aliasing from G-buffer discontinuities, since MSAA and a fat G-buffer did not mix
// on its hardware. The structure of its shader: a normal test over the four diagonal neighbours,
// a depth second-difference test over four pairs of opposite neighbours, a blur weight from both,
// and four bilinear taps along the diagonals scaled by it.
#include <algorithm>
#include <cmath>

#include <tbb/parallel_for.h>

#include "dsr/post.hpp"
#include "post/texel_sampling.hpp"

namespace dsr {
namespace {

constexpr int kDiagonals[4][2] = {{-1, -1}, {1, 1}, {1, -1}, {-1, 1}};
// The four pairs of opposite neighbours the depth test takes: the two diagonals, across and down.
constexpr int kOpposites[4][2] = {{-1, -1}, {1, -1}, {1, 0}, {0, 1}};

} // namespace

PostGBuffer post_gbuffer(const GBuffer &gb, const Camera &camera) {
  PostGBuffer g;
  g.width = gb.width;
  g.height = gb.height;
  const size_t n = gb.pixel_count();
  g.view_depth.resize(n);
  for (size_t i = 0; i < n; ++i)
    g.view_depth[i] = gb.covered(i) ? camera.view_depth(gb.depth[i]) : INFINITY;
  for (size_t c = 0; c < 3; ++c) {
    const float *plane = gb.plane(Layer::N, int(c));
    g.normal[c] = plane ? std::vector<float>(plane, plane + n) : std::vector<float>(n, 0.0f);
  }
  return g;
}

RgbImage edge_blur(const EdgeBlurStage &s, const RgbImage &image, const PostGBuffer &g) {
  RgbImage out;
  out.width = image.width;
  out.height = image.height;
  const size_t n = size_t(image.width) * size_t(image.height);
  for (Plane<float> &p : out.rgb)
    size_plane(p, n);
  const ClampedTexels at{image.width, image.height};
  const auto normal = [&](size_t i) { return glm::vec3(g.normal[0][i], g.normal[1][i], g.normal[2][i]); };
  tbb::parallel_for(0, image.height, [&](int y) {
    for (int x = 0; x < image.width; ++x) {
      const size_t c = at(x, y);
      const float z = g.view_depth[c];
      const bool sky = !std::isfinite(z);
      float ne = 0.0f, de = 0.0f;
      // The sky is smooth next to the sky and an edge next to a surface, in both tests.
      for (const auto &d : kDiagonals) {
        const size_t k = at(x + d[0], y + d[1]);
        const bool similar = sky || !std::isfinite(g.view_depth[k])
                                 ? sky == !std::isfinite(g.view_depth[k])
                                 : glm::dot(normal(c), normal(k)) >= s.normal_barrier;
        ne += similar ? 0.25f : 0.0f;
      }
      for (const auto &d : kOpposites) {
        const float a = g.view_depth[at(x + d[0], y + d[1])], b = g.view_depth[at(x - d[0], y - d[1])];
        const bool smooth =
            sky ? !std::isfinite(a) && !std::isfinite(b) : std::abs(2.0f * z - a - b) <= s.depth_barrier * z;
        de += smooth ? 0.25f : 0.0f;
      }
      const float w = (1.0f - de * ne) * s.kernel;
      const float u = float(x) + 0.5f, v = float(y) + 0.5f;
      glm::vec3 sum(0.0f);
      for (const auto &d : kDiagonals)
        sum += bilinear(u + w * float(d[0]), v + w * float(d[1]), [&](int tx, int ty) { return image.at(at(tx, ty)); });
      out.set(c, w == 0.0f ? image.at(c) : sum * 0.25f);
    }
  });
  return out;
}

} // namespace dsr
