// Compiled once per Highway target (foreach_target.h re-includes this file).
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "lighting/cull_kernel.cpp"
#include <hwy/foreach_target.h> // IWYU pragma: keep

#include <hwy/highway.h>

#include "lighting/cull_kernel.hpp"

HWY_BEFORE_NAMESPACE();
namespace dsr::kernel::HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

using D = hn::ScalableTag<float>;
using DU = hn::RebindToUnsigned<D>;
using V = hn::Vec<D>;
using M = hn::Mask<D>;

struct Query {
  V tiles_first, tiles_last;
  V lo[3], hi[3];
};

HWY_INLINE Query make_query(float tiles_first, float tiles_last, const float box_min[3], const float box_max[3]) {
  const D d;
  Query q{hn::Set(d, tiles_first), hn::Set(d, tiles_last), {}, {}};
  for (int c = 0; c < 3; ++c) {
    q.lo[c] = hn::Set(d, box_min[c]);
    q.hi[c] = hn::Set(d, box_max[c]);
  }
  return q;
}

// Spheres i .. i + lanes that meet the query's box and tile range.
HWY_INLINE M meets(const Spheres &s, size_t i, const Query &q) {
  const D d;
  // d = c - clamp(c, min, max); dot(d, d) <= r * r in GLM's operation order.
  V squared[3];
  for (int c = 0; c < 3; ++c) {
    const V center = hn::LoadU(d, s.center[c] + i);
    const V offset = hn::Sub(center, hn::Min(hn::Max(center, q.lo[c]), q.hi[c]));
    squared[c] = hn::Mul(offset, offset);
  }
  const V distance2 = hn::Add(hn::Add(squared[0], squared[1]), squared[2]);
  const M overlaps = hn::And(hn::Le(hn::LoadU(d, s.tile_first + i), q.tiles_last),
                             hn::Le(q.tiles_first, hn::LoadU(d, s.tile_last + i)));
  return hn::And(overlaps, hn::Le(distance2, hn::LoadU(d, s.radius2 + i)));
}

size_t FilterSpheres(const Spheres &in, size_t count, float rows_first, float rows_last, float tiles_first,
                     float tiles_last, const float box_min[3], const float box_max[3], const Spheres &out) {
  const D d;
  const DU du;
  const Query q = make_query(tiles_first, tiles_last, box_min, box_max);
  const V first_row = hn::Set(d, rows_first), last_row = hn::Set(d, rows_last);
  size_t written = 0;
  for (size_t i = 0; i < count; i += hn::Lanes(d)) {
    const V row_first = hn::LoadU(d, in.row_first + i), row_last = hn::LoadU(d, in.row_last + i);
    const M m = hn::And(hn::And(hn::Le(row_first, last_row), hn::Le(first_row, row_last)), meets(in, i, q));
    for (int c = 0; c < 3; ++c)
      hn::CompressStore(hn::LoadU(d, in.center[c] + i), m, d, out.center[c] + written);
    hn::CompressStore(hn::LoadU(d, in.radius2 + i), m, d, out.radius2 + written);
    hn::CompressStore(hn::LoadU(d, in.tile_first + i), m, d, out.tile_first + written);
    hn::CompressStore(hn::LoadU(d, in.tile_last + i), m, d, out.tile_last + written);
    hn::CompressStore(row_first, m, d, out.row_first + written);
    hn::CompressStore(row_last, m, d, out.row_last + written);
    written += hn::CompressStore(hn::LoadU(du, in.light + i), hn::RebindMask(du, m), du, out.light + written);
  }
  return written;
}

size_t LightsMeetingBox(const Spheres &in, size_t count, float tile, const float box_min[3], const float box_max[3],
                        uint32_t *out) {
  const D d;
  const DU du;
  const Query q = make_query(tile, tile, box_min, box_max);
  size_t written = 0;
  for (size_t i = 0; i < count; i += hn::Lanes(d))
    written += hn::CompressStore(hn::LoadU(du, in.light + i), hn::RebindMask(du, meets(in, i, q)), du, out + written);
  return written;
}

} // namespace dsr::kernel::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace dsr::kernel {

HWY_EXPORT(FilterSpheres);
HWY_EXPORT(LightsMeetingBox);

size_t filter_spheres(const Spheres &in, size_t count, float rows_first, float rows_last, float tiles_first,
                      float tiles_last, const float box_min[3], const float box_max[3], const Spheres &out) {
  return HWY_DYNAMIC_DISPATCH(FilterSpheres)(in, count, rows_first, rows_last, tiles_first, tiles_last, box_min,
                                             box_max, out);
}

size_t lights_meeting_box(const Spheres &in, size_t count, float tile, const float box_min[3], const float box_max[3],
                          uint32_t *out) {
  return HWY_DYNAMIC_DISPATCH(LightsMeetingBox)(in, count, tile, box_min, box_max, out);
}

} // namespace dsr::kernel
#endif
