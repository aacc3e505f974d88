#include "compare/edge_mask.hpp"

#include <algorithm>
#include <cmath>

#include "dsr/error.hpp"

namespace dsr {

namespace {

const std::vector<uint32_t> &id_channel(const CompareImage &ref, const char *name, const char *mask) {
  const int c = ref.find(name);
  if (c < 0 || !ref.channels[size_t(c)].integer_id)
    throw Error(ref.file.string(), std::string("ignore_edges ") + mask + " needs REF's uint channel " + name +
                                       " (render it with the id layer)");
  return ref.channels[size_t(c)].ids;
}

} // namespace

EdgeMaskResult edge_mask(const CompareImage &ref, EdgeMask mask, double edge_depth) {
  const int W = ref.width, H = ref.height;
  const size_t n = size_t(W) * size_t(H);
  EdgeMaskResult out;
  out.rule.assign(n, EdgeRule::Kept);
  if (mask == EdgeMask::None) return out;

  const bool triangles = mask == EdgeMask::Triangles;
  const char *mask_name = triangles ? "triangles" : "silhouettes";
  const std::vector<uint32_t> &inst = id_channel(ref, "id.inst", mask_name);
  const std::vector<uint32_t> &other = id_channel(ref, triangles ? "id.prim" : "id.mat", mask_name);
  const int a = ref.find("A"), z = ref.find("Z");
  const std::vector<float> *alpha = a >= 0 ? &ref.channels[size_t(a)].values : nullptr;
  const std::vector<float> *depth = z >= 0 && !triangles ? &ref.channels[size_t(z)].values : nullptr;
  out.depth_rule = depth != nullptr;

  auto covered = [&](size_t i) { return alpha ? (*alpha)[i] > 0.0f : inst[i] != 0xFFFFFFFFu; };
  // A depth discontinuity, not a slope: 1/Z is affine across a plane in screen space, so its
  // second difference through a pixel is 0 on any plane and about edge_depth / Z where the depth
  // jumps by a factor 1 + edge_depth. Tested along the row, the column and both diagonals.
  auto depth_edge = [&](int x, int y) {
    const auto inverse = [&](int px, int py) { return 1.0 / double((*depth)[size_t(py) * size_t(W) + size_t(px)]); };
    if (x == 0 || y == 0 || x == W - 1 || y == H - 1) return false;
    const double c = inverse(x, y);
    static constexpr int kDirections[4][2] = {{1, 0}, {0, 1}, {1, 1}, {1, -1}};
    for (const auto &d : kDirections) {
      const double a = inverse(x - d[0], y - d[1]), b = inverse(x + d[0], y + d[1]);
      if (!(a > 0.0 && b > 0.0 && c > 0.0) || !std::isfinite(a + b + c)) continue; // a coverage change
      if (std::abs(a + b - 2.0 * c) > edge_depth * c) return true;
    }
    return false;
  };
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const size_t i = size_t(y) * size_t(W) + size_t(x);
      EdgeRule found = EdgeRule::Kept;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const size_t j = size_t(std::clamp(y + dy, 0, H - 1)) * size_t(W) + size_t(std::clamp(x + dx, 0, W - 1));
          EdgeRule r = EdgeRule::Kept;
          if (triangles) {
            if (inst[j] != inst[i] || other[j] != other[i]) r = EdgeRule::Triangle;
          } else if (covered(j) != covered(i)) {
            r = EdgeRule::Coverage;
          } else if (inst[j] != inst[i]) {
            r = EdgeRule::Instance;
          } else if (other[j] != other[i]) {
            r = EdgeRule::Material;
          }
          // The first rule in the order of EdgeRule names the pixel.
          if (r != EdgeRule::Kept && (found == EdgeRule::Kept || r < found)) found = r;
        }
      if (found == EdgeRule::Kept && depth && covered(i) && depth_edge(x, y)) found = EdgeRule::Depth;
      out.rule[i] = found;
    }
  return out;
}

} // namespace dsr
