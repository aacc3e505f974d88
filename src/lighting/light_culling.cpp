// Tiled light culling (docs/design.md, section 6), in phases that each read what the one
// before wrote: every light's view-space bounds and screen rectangle of tiles; every tile's
// view-space box between its nearest and farthest visible depth; per band of tile rows, the lights
// that may reach the band, then per row and tile those that meet the tile; the rows' lists joined.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <glm/gtc/type_ptr.hpp>

#include "dsr/lighting_pass.hpp"
#include "lighting/cull_kernel.hpp"

namespace dsr {

float light_cull_radius(const Light &light, float threshold) {
  if (light.type == LightType::Directional) return std::numeric_limits<float>::infinity();
  if (light.range) return *light.range;
  const float brightest = light.intensity * std::max({light.color.r, light.color.g, light.color.b});
  return brightest > 0.0f ? std::sqrt(brightest / threshold) : 0.0f;
}

namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

// Rows of tiles handled together: a band's lights are found once, then each row picks from them.
constexpr size_t kBandRows = 4;

struct Box {
  glm::vec3 min{kInf}, max{-kInf};
};

// A rectangle of tiles, inclusive; empty when x1 < x0.
struct TileRect {
  int x0, y0, x1, y1;
};

// The image's tiles and the camera they are seen from: what every phase reads.
struct TileFrame {
  const Camera &camera;
  glm::mat4 clip_to_view;
  int width, height, tile, tiles_x, tiles_y;

  size_t tiles() const { return size_t(tiles_x) * size_t(tiles_y); }
  size_t bands() const { return (size_t(tiles_y) + kBandRows - 1) / kBandRows; }
  // The first and last tile row of a band.
  std::pair<size_t, size_t> band_rows(size_t band) const {
    const size_t first = band * kBandRows;
    return {first, std::min(first + kBandRows, size_t(tiles_y)) - 1};
  }
  glm::vec3 unproject(float x, float y, float z) const {
    const glm::vec4 p = clip_to_view * glm::vec4(x, y, z, 1.0f);
    return glm::vec3(p) / p.w;
  }
};

TileFrame tile_frame(const GBuffer &gb, const Camera &camera, int tile) {
  return {camera,
          glm::inverse(camera.projection),
          gb.width,
          gb.height,
          tile,
          (gb.width + tile - 1) / tile,
          (gb.height + tile - 1) / tile};
}

size_t whole_vectors(size_t n) { return (n + kernel::kCullLanes - 1) / kernel::kCullLanes * kernel::kCullLanes; }

// ---- Phase 1: lights ----

// A light in view space, as the tile tests need it.
struct LightBounds {
  bool everywhere = false;
  glm::vec3 center{0.0f};
  float radius = 0.0f;
  bool spot = false;
  glm::vec3 axis{0.0f}; // where the spot shines, view space
  float cos_outer = 0.0f, sin_outer = 0.0f;
};

// Cone (apex, axis, half angle, length) against a sphere (Wronski 2016, "Cull that cone!").
bool cone_meets_sphere(const LightBounds &l, const glm::vec3 &center, float radius) {
  const glm::vec3 v = center - l.center;
  const float v2 = glm::dot(v, v), along = glm::dot(v, l.axis);
  const float closest = l.cos_outer * std::sqrt(std::max(v2 - along * along, 0.0f)) - along * l.sin_outer;
  return !(closest > radius || along > radius + l.radius || along < -radius);
}

LightBounds light_bounds(const Light &light, const Camera &camera, const LightingSettings &settings) {
  LightBounds b;
  b.radius = light_cull_radius(light, settings.light_threshold);
  b.everywhere = !settings.tiled_culling || std::isinf(b.radius);
  b.center = glm::vec3(camera.world_to_camera * glm::vec4(light.position, 1.0f));
  if (light.type == LightType::Spot) {
    b.spot = true;
    b.axis = glm::normalize(glm::vec3(camera.world_to_camera * glm::vec4(light.direction, 0.0f)));
    b.cos_outer = std::cos(light.outer_cone_angle);
    b.sin_outer = std::sin(light.outer_cone_angle);
  }
  return b;
}

// The conservative rectangle of tiles of a light's view-space bounding box projected to the
// screen. In perspective only the part of the box in front of the eye can reach a visible point:
// the box is cut at half the near distance (visible points lie beyond the near plane, up to
// rounding), and a light wholly behind that plane reaches no tile (the rectangle is empty).
TileRect screen_rect(const LightBounds &b, const TileFrame &frame) {
  const glm::vec3 box_min = b.center - b.radius;
  glm::vec3 box_max = b.center + b.radius;
  if (frame.camera.type == ProjectionType::Perspective) {
    const float cut = -0.5f * frame.camera.znear;
    if (box_min.z > cut) return {0, 0, -1, -1};
    box_max.z = std::min(box_max.z, cut);
  }
  glm::vec2 lo(kInf), hi(-kInf);
  for (int corner = 0; corner < 8; ++corner) {
    const glm::vec3 p((corner & 1) ? box_max.x : box_min.x, (corner & 2) ? box_max.y : box_min.y,
                      (corner & 4) ? box_max.z : box_min.z);
    const glm::vec4 c = frame.camera.projection * glm::vec4(p, 1.0f);
    const glm::vec2 ndc = glm::vec2(c) / c.w;
    lo = glm::min(lo, ndc);
    hi = glm::max(hi, ndc);
  }
  // NDC to pixels (y down), widened by a pixel for rounding, then to tiles.
  const float px0 = (lo.x + 1.0f) * 0.5f * float(frame.width) - 1.0f,
              px1 = (hi.x + 1.0f) * 0.5f * float(frame.width) + 1.0f;
  const float py0 = (1.0f - hi.y) * 0.5f * float(frame.height) - 1.0f,
              py1 = (1.0f - lo.y) * 0.5f * float(frame.height) + 1.0f;
  const auto to_tile = [&](float v, int count) {
    return int(std::clamp(std::floor(v / float(frame.tile)), -1.0f, float(count)));
  };
  return {std::max(0, to_tile(px0, frame.tiles_x)), std::max(0, to_tile(py0, frame.tiles_y)),
          std::min(frame.tiles_x - 1, to_tile(px1, frame.tiles_x)),
          std::min(frame.tiles_y - 1, to_tile(py1, frame.tiles_y))};
}

// Light spheres for the culling kernel, owning their planes.
struct SphereStorage {
  std::array<std::vector<float>, 8> planes; // center x, y, z, radius², first and last tile, first and last row
  std::vector<uint32_t> light;

  // At least n entries; new ones are padding (first tile +infinity: they reach no tile).
  void resize(size_t n) {
    if (light.size() >= n) return;
    for (std::vector<float> &plane : planes)
      plane.resize(n, kInf);
    light.resize(n, 0);
  }
  // Entries [first, last) become padding.
  void pad(size_t first, size_t last) {
    std::fill(planes[4].begin() + ptrdiff_t(first), planes[4].begin() + ptrdiff_t(last), kInf);
  }
  void set(size_t k, const LightBounds &b, const TileRect &rect, uint32_t index) {
    planes[0][k] = b.center.x;
    planes[1][k] = b.center.y;
    planes[2][k] = b.center.z;
    planes[3][k] = b.everywhere ? kInf : b.radius * b.radius;
    planes[4][k] = float(rect.x0);
    planes[5][k] = float(rect.x1);
    planes[6][k] = float(rect.y0);
    planes[7][k] = float(rect.y1);
    light[k] = index;
  }
  kernel::Spheres at(size_t first) {
    return {{planes[0].data() + first, planes[1].data() + first, planes[2].data() + first},
            planes[3].data() + first,
            planes[4].data() + first,
            planes[5].data() + first,
            planes[6].data() + first,
            planes[7].data() + first,
            light.data() + first};
  }
};

// Every light's bounds, and its sphere and rectangle in light order, padded to whole vectors.
struct CullLights {
  std::vector<LightBounds> bounds;
  SphereStorage spheres;
  size_t sphere_count = 0; // padded
  bool cones = false;      // some spot light is culled by its cone
};

CullLights bound_lights(const std::vector<Light> &lights, const TileFrame &frame, const LightingSettings &settings) {
  CullLights out;
  out.bounds.resize(lights.size());
  out.sphere_count = whole_vectors(lights.size());
  out.spheres.resize(out.sphere_count);
  const TileRect everything{0, 0, frame.tiles_x - 1, frame.tiles_y - 1};
  for (size_t i = 0; i < lights.size(); ++i) {
    const LightBounds &b = out.bounds[i] = light_bounds(lights[i], frame.camera, settings);
    out.cones = out.cones || (b.spot && !b.everywhere);
    out.spheres.set(i, b, b.everywhere ? everything : screen_rect(b, frame), uint32_t(i));
  }
  return out;
}

// ---- Phase 2: tiles ----

// A tile's view-space box between its nearest and farthest visible depth.
struct TileBox {
  bool visible = false;
  Box box;
  glm::vec3 center{0.0f};
  float radius = 0.0f;
};

// The least and greatest visible depth of each tile of row ty, from the geometry pass's bounds
// per block of pixels (a tile is whole blocks; blocks past the image's edge do not exist).
void row_depth_from_blocks(const GBuffer &gb, const TileFrame &frame, size_t ty, std::vector<float> &zmin,
                           std::vector<float> &zmax) {
  const int block = gb.depth_block;
  const size_t blocks_x = size_t((gb.width + block - 1) / block);
  const int y0 = int(ty) * frame.tile, y1 = std::min(y0 + frame.tile, gb.height);
  const size_t by0 = size_t(y0 / block), by1 = size_t((y1 + block - 1) / block);
  for (int tx = 0; tx < frame.tiles_x; ++tx) {
    const size_t bx0 = size_t(tx * frame.tile / block),
                 bx1 = size_t((std::min((tx + 1) * frame.tile, gb.width) + block - 1) / block);
    float lo = kInf, hi = -kInf;
    for (size_t by = by0; by < by1; ++by)
      for (size_t bx = bx0; bx < bx1; ++bx) {
        lo = std::min(lo, gb.depth_block_min[by * blocks_x + bx]);
        hi = std::max(hi, gb.depth_block_max[by * blocks_x + bx]);
      }
    zmin[size_t(tx)] = lo;
    zmax[size_t(tx)] = hi;
  }
}

// The same from every pixel of Z: the image rows in memory order into per-column bounds
// (element-wise, so it vectorizes), then each tile's columns. Sky pixels hold depth +infinity
// (the clear value): they lower no bound and raise none.
void row_depth_from_pixels(const GBuffer &gb, const TileFrame &frame, size_t ty, std::vector<float> &column_min,
                           std::vector<float> &column_max, std::vector<float> &zmin, std::vector<float> &zmax) {
  const float *view_depth = gb.plane(Layer::Z, 0);
  const int y0 = int(ty) * frame.tile, y1 = std::min(y0 + frame.tile, gb.height);
  std::fill(column_min.begin(), column_min.end(), kInf);
  std::fill(column_max.begin(), column_max.end(), -kInf);
  for (int y = y0; y < y1; ++y) {
    const float *__restrict row = view_depth + size_t(y) * size_t(gb.width);
    float *__restrict lo = column_min.data(), *__restrict hi = column_max.data();
    for (int x = 0; x < gb.width; ++x) {
      const float z = row[x];
      lo[x] = z < lo[x] ? z : lo[x];
      hi[x] = z > hi[x] && z < kInf ? z : hi[x];
    }
  }
  for (int tx = 0; tx < frame.tiles_x; ++tx) {
    float lo = kInf, hi = -kInf;
    for (int x = tx * frame.tile; x < std::min((tx + 1) * frame.tile, gb.width); ++x) {
      lo = std::min(lo, column_min[size_t(x)]);
      hi = std::max(hi, column_max[size_t(x)]);
    }
    zmin[size_t(tx)] = lo;
    zmax[size_t(tx)] = hi;
  }
}

// The view-space box of tile (tx, ty) between view depths zmin <= zmax: its four corner rays cut
// at the two depths, widened for rounding.
TileBox tile_box(const TileFrame &frame, int tx, int ty, float zmin, float zmax) {
  TileBox tile;
  const int x0 = tx * frame.tile, x1 = std::min(x0 + frame.tile, frame.width);
  const int y0 = ty * frame.tile, y1 = std::min(y0 + frame.tile, frame.height);
  for (int corner = 0; corner < 4; ++corner) {
    const float px = float((corner & 1) ? x1 : x0), py = float((corner & 2) ? y1 : y0);
    const float nx = 2.0f * px / float(frame.width) - 1.0f, ny = 1.0f - 2.0f * py / float(frame.height);
    // Two points of the corner's ray; NDC depths 0.25 and 0.75 are finite for finite,
    // infinite and reversed projections alike.
    const glm::vec3 a = frame.unproject(nx, ny, 0.25f), b = frame.unproject(nx, ny, 0.75f);
    for (float depth : {zmin, zmax}) {
      // The point of the ray a + s (b - a) at view depth -z = depth.
      const float s = (-depth - a.z) / (b.z - a.z);
      const glm::vec3 p = a + s * (b - a);
      tile.box.min = glm::min(tile.box.min, p);
      tile.box.max = glm::max(tile.box.max, p);
    }
  }
  // Slack for the float rounding of the corners: a tile must never lose a light that reaches it.
  const glm::vec3 slack = 1e-4f * (glm::abs(tile.box.min) + glm::abs(tile.box.max)) + 1e-6f;
  tile.box.min -= slack;
  tile.box.max += slack;
  tile.visible = true;
  tile.center = 0.5f * (tile.box.min + tile.box.max);
  tile.radius = 0.5f * glm::length(tile.box.max - tile.box.min);
  return tile;
}

// Every tile's box (not visible where no pixel is covered), band by band in parallel. The depth
// bounds come from the geometry pass's blocks when a tile is whole blocks, otherwise from Z.
std::vector<TileBox> find_tile_boxes(const GBuffer &gb, const TileFrame &frame) {
  std::vector<TileBox> boxes(frame.tiles());
  const bool use_blocks = gb.depth_block > 0 && frame.tile % gb.depth_block == 0;
  tbb::parallel_for(tbb::blocked_range<size_t>(0, frame.bands(), 1), [&](const tbb::blocked_range<size_t> &r) {
    std::vector<float> zmin(size_t(frame.tiles_x)), zmax(size_t(frame.tiles_x));
    std::vector<float> column_min(size_t(gb.width)), column_max(size_t(gb.width));
    for (size_t band = r.begin(); band != r.end(); ++band) {
      const auto [band_first, band_last] = frame.band_rows(band);
      for (size_t ty = band_first; ty <= band_last; ++ty) {
        if (use_blocks)
          row_depth_from_blocks(gb, frame, ty, zmin, zmax);
        else
          row_depth_from_pixels(gb, frame, ty, column_min, column_max, zmin, zmax);
        for (int tx = 0; tx < frame.tiles_x; ++tx)
          if (zmin[size_t(tx)] <= zmax[size_t(tx)]) // otherwise nothing visible: nothing to shade
            boxes[ty * size_t(frame.tiles_x) + size_t(tx)] =
                tile_box(frame, tx, int(ty), zmin[size_t(tx)], zmax[size_t(tx)]);
      }
    }
  });
  return boxes;
}

// ---- Phase 3: lists ----

// The visible tiles of tile rows [row_first, row_last], as a span of columns and one box around
// theirs: a light that misses the box misses each of the tiles.
struct Region {
  int first, last; // no visible tile: last < 0
  Box box;
};

Region region_of(const std::vector<TileBox> &boxes, const TileFrame &frame, size_t row_first, size_t row_last) {
  Region region{frame.tiles_x, -1, {}};
  for (size_t ty = row_first; ty <= row_last; ++ty)
    for (int tx = 0; tx < frame.tiles_x; ++tx) {
      const TileBox &tb = boxes[ty * size_t(frame.tiles_x) + size_t(tx)];
      if (!tb.visible) continue;
      region.first = std::min(region.first, tx);
      region.last = std::max(region.last, tx);
      region.box.min = glm::min(region.box.min, tb.box.min);
      region.box.max = glm::max(region.box.max, tb.box.max);
    }
  return region;
}

// The spheres of `in` whose rectangle meets rows [row_first, row_last] and the region's span, and
// that meet its box, in light order, padded to whole vectors; returns how many, unpadded.
size_t keep_spheres(const kernel::Spheres &in, size_t count, size_t row_first, size_t row_last, const Region &region,
                    SphereStorage &out) {
  out.resize(count);
  const size_t kept =
      kernel::filter_spheres(in, count, float(row_first), float(row_last), float(region.first), float(region.last),
                             glm::value_ptr(region.box.min), glm::value_ptr(region.box.max), out.at(0));
  out.pad(kept, whole_vectors(kept));
  return kept;
}

// One tile row's lists: offsets[tx + 1] - offsets[tx] lights of `lights` for tile tx.
struct RowLists {
  std::vector<uint32_t> offsets, lights;
};

// The lights of `candidates` (count of them, padded) that reach each visible tile of row ty, in
// light order: those whose rectangle holds the tile and whose sphere meets its box, and for spot
// lights whose cone meets its bounding sphere.
void list_row(const TileFrame &frame, const CullLights &culled, const std::vector<TileBox> &boxes, size_t ty,
              const Region &region, SphereStorage &candidates, size_t count, RowLists &row) {
  const size_t first_tile = ty * size_t(frame.tiles_x);
  size_t listed = 0;
  for (int tx = region.first; tx <= region.last; ++tx) {
    const TileBox &tb = boxes[first_tile + size_t(tx)];
    if (tb.visible) {
      if (row.lights.size() < listed + count) row.lights.resize(std::max(2 * row.lights.size(), listed + count));
      uint32_t *out = row.lights.data() + listed;
      const size_t met = kernel::lights_meeting_box(candidates.at(0), count, float(tx), glm::value_ptr(tb.box.min),
                                                    glm::value_ptr(tb.box.max), out);
      // Spot lights keep only the tiles their cone meets (in place, order kept).
      const uint32_t *end =
          culled.cones ? std::remove_if(out, out + met,
                                        [&](uint32_t i) {
                                          const LightBounds &b = culled.bounds[i];
                                          return b.spot && !b.everywhere && !cone_meets_sphere(b, tb.center, tb.radius);
                                        })
                       : out + met;
      listed += size_t(end - out);
    }
    row.offsets[size_t(tx) + 1] = uint32_t(listed);
  }
  for (size_t tx = size_t(region.last) + 2; tx <= size_t(frame.tiles_x); ++tx)
    row.offsets[tx] = uint32_t(listed);
  row.lights.resize(listed);
}

// Every row's lists, band by band in parallel: a band's spheres are those that meet the band's
// region; each row's candidates are the band's spheres that meet the row's region.
std::vector<RowLists> list_rows(const TileFrame &frame, CullLights &culled, const std::vector<TileBox> &boxes) {
  std::vector<RowLists> rows(size_t(frame.tiles_y));
  tbb::parallel_for(tbb::blocked_range<size_t>(0, frame.bands(), 1), [&](const tbb::blocked_range<size_t> &r) {
    SphereStorage band_spheres, candidates;
    for (size_t band = r.begin(); band != r.end(); ++band) {
      const auto [band_first, band_last] = frame.band_rows(band);
      for (size_t ty = band_first; ty <= band_last; ++ty)
        rows[ty].offsets.assign(size_t(frame.tiles_x) + 1, 0);
      const Region band_region = region_of(boxes, frame, band_first, band_last);
      if (band_region.last < 0) continue; // nothing visible
      const size_t band_kept =
          keep_spheres(culled.spheres.at(0), culled.sphere_count, band_first, band_last, band_region, band_spheres);
      if (band_kept == 0) continue;
      for (size_t ty = band_first; ty <= band_last; ++ty) {
        const Region region = region_of(boxes, frame, ty, ty);
        if (region.last < 0) continue;
        const size_t kept = keep_spheres(band_spheres.at(0), whole_vectors(band_kept), ty, ty, region, candidates);
        if (kept > 0) list_row(frame, culled, boxes, ty, region, candidates, whole_vectors(kept), rows[ty]);
      }
    }
  });
  return rows;
}

// The rows' lists joined into one grid, with each tile's visibility.
LightGrid join_rows(const TileFrame &frame, const std::vector<TileBox> &boxes, const std::vector<RowLists> &rows) {
  LightGrid grid;
  grid.tile = frame.tile;
  grid.tiles_x = frame.tiles_x;
  grid.tiles_y = frame.tiles_y;
  const size_t tiles = frame.tiles();
  grid.visible.resize(tiles);
  for (size_t t = 0; t < tiles; ++t)
    grid.visible[t] = boxes[t].visible ? 1 : 0;
  grid.offsets.assign(tiles + 1, 0);
  for (size_t ty = 0; ty < size_t(grid.tiles_y); ++ty) {
    const uint32_t base = grid.offsets[ty * size_t(grid.tiles_x)];
    for (size_t tx = 0; tx < size_t(grid.tiles_x); ++tx)
      grid.offsets[ty * size_t(grid.tiles_x) + tx + 1] = base + rows[ty].offsets[tx + 1];
    grid.lights.insert(grid.lights.end(), rows[ty].lights.begin(), rows[ty].lights.end());
  }
  return grid;
}

} // namespace

LightGrid cull_lights(const GBuffer &gb, const Camera &camera, const std::vector<Light> &lights,
                      const LightingSettings &settings) {
  const TileFrame frame = tile_frame(gb, camera, settings.tile);
  CullLights culled = bound_lights(lights, frame, settings);
  const std::vector<TileBox> boxes = find_tile_boxes(gb, frame);
  return join_rows(frame, boxes, list_rows(frame, culled, boxes));
}

} // namespace dsr
