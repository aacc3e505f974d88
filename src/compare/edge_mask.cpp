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
  auto depth_edge = [&](size_t i, size_t j) {
    const double zi = (*depth)[i], zj = (*depth)[j];
    if (!std::isfinite(zi) || !std::isfinite(zj)) return false; // a coverage change, not a depth jump
    return std::abs(zi - zj) > edge_depth * std::min(zi, zj);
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
          } else if (depth && depth_edge(i, j)) {
            r = EdgeRule::Depth;
          }
          // The first rule in the order of EdgeRule names the pixel.
          if (r != EdgeRule::Kept && (found == EdgeRule::Kept || r < found)) found = r;
        }
      out.rule[i] = found;
    }
  return out;
}

} // namespace dsr
