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

struct Box {
  glm::vec3 min{std::numeric_limits<float>::infinity()}, max{-std::numeric_limits<float>::infinity()};
};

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

// Light spheres for the culling kernel, owning their planes.
struct SphereStorage {
  std::array<std::vector<float>, 8> planes; // center x, y, z, radius², first and last tile, first and last row
  std::vector<uint32_t> light;

  // At least n entries; new ones are padding (first tile +infinity: they reach no tile).
  void resize(size_t n) {
    if (light.size() >= n) return;
    for (std::vector<float> &plane : planes)
      plane.resize(n, std::numeric_limits<float>::infinity());
    light.resize(n, 0);
  }
  // Entries [first, last) become padding.
  void pad(size_t first, size_t last) {
    std::fill(planes[4].begin() + ptrdiff_t(first), planes[4].begin() + ptrdiff_t(last),
              std::numeric_limits<float>::infinity());
  }
  template <class Rect> void set(size_t k, const LightBounds &b, const Rect &rect, uint32_t index) {
    planes[0][k] = b.center.x;
    planes[1][k] = b.center.y;
    planes[2][k] = b.center.z;
    planes[3][k] = b.everywhere ? std::numeric_limits<float>::infinity() : b.radius * b.radius;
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

} // namespace

LightGrid cull_lights(const GBuffer &gb, const Camera &camera, const std::vector<Light> &lights,
                      const LightingSettings &settings) {
  LightGrid grid;
  grid.tile = settings.tile;
  grid.tiles_x = (gb.width + grid.tile - 1) / grid.tile;
  grid.tiles_y = (gb.height + grid.tile - 1) / grid.tile;
  const size_t tiles = size_t(grid.tiles_x) * size_t(grid.tiles_y);
  const glm::mat4 clip_to_view = glm::inverse(camera.projection);
  auto unproject = [&](float x, float y, float z) {
    const glm::vec4 p = clip_to_view * glm::vec4(x, y, z, 1.0f);
    return glm::vec3(p) / p.w;
  };
  const auto whole_vectors = [](size_t n) {
    return (n + kernel::kCullLanes - 1) / kernel::kCullLanes * kernel::kCullLanes;
  };
  // Each light's view-space bounds and its conservative rectangle of tiles, from its view-space
  // bounding box projected to the screen. In perspective only the part of the box in front of the
  // eye can reach a visible point: the box is cut at half the near distance (visible points lie
  // beyond the near plane, up to rounding), and a light wholly behind that plane reaches no tile.
  // Then every light's sphere and rectangle, in light order, padded to whole vectors: each band of
  // tile rows picks those that may reach it (kernel::filter_spheres), and each tile tests only those.
  struct TileRect {
    int x0, y0, x1, y1;
  };
  // The light's rectangle of tiles (empty when it lies wholly behind the cut).
  const bool perspective = camera.type == ProjectionType::Perspective;
  const auto screen_rect = [&](const LightBounds &b) -> TileRect {
    const glm::vec3 box_min = b.center - b.radius;
    glm::vec3 box_max = b.center + b.radius;
    if (perspective) {
      const float cut = -0.5f * camera.znear;
      if (box_min.z > cut) return {0, 0, -1, -1};
      box_max.z = std::min(box_max.z, cut);
    }
    glm::vec2 lo(std::numeric_limits<float>::infinity()), hi(-std::numeric_limits<float>::infinity());
    for (int corner = 0; corner < 8; ++corner) {
      const glm::vec3 p((corner & 1) ? box_max.x : box_min.x, (corner & 2) ? box_max.y : box_min.y,
                        (corner & 4) ? box_max.z : box_min.z);
      const glm::vec4 c = camera.projection * glm::vec4(p, 1.0f);
      const glm::vec2 ndc = glm::vec2(c) / c.w;
      lo = glm::min(lo, ndc);
      hi = glm::max(hi, ndc);
    }
    // NDC to pixels (y down), widened by a pixel for rounding, then to tiles.
    const float px0 = (lo.x + 1.0f) * 0.5f * float(gb.width) - 1.0f,
                px1 = (hi.x + 1.0f) * 0.5f * float(gb.width) + 1.0f;
    const float py0 = (1.0f - hi.y) * 0.5f * float(gb.height) - 1.0f,
                py1 = (1.0f - lo.y) * 0.5f * float(gb.height) + 1.0f;
    const auto to_tile = [&](float v, int count) {
      return int(std::clamp(std::floor(v / float(grid.tile)), -1.0f, float(count)));
    };
    return {std::max(0, to_tile(px0, grid.tiles_x)), std::max(0, to_tile(py0, grid.tiles_y)),
            std::min(grid.tiles_x - 1, to_tile(px1, grid.tiles_x)),
            std::min(grid.tiles_y - 1, to_tile(py1, grid.tiles_y))};
  };
  std::vector<LightBounds> bounds(lights.size());
  const size_t sphere_count = whole_vectors(lights.size());
  SphereStorage spheres;
  bool cones = false;
  const TileRect everything{0, 0, grid.tiles_x - 1, grid.tiles_y - 1};
  spheres.resize(sphere_count);
  for (size_t i = 0; i < lights.size(); ++i) {
    const Light &l = lights[i];
    LightBounds &b = bounds[i];
    b.radius = light_cull_radius(l, settings.light_threshold);
    b.everywhere = !settings.tiled_culling || std::isinf(b.radius);
    b.center = glm::vec3(camera.world_to_camera * glm::vec4(l.position, 1.0f));
    if (l.type == LightType::Spot) {
      b.spot = true;
      b.axis = glm::normalize(glm::vec3(camera.world_to_camera * glm::vec4(l.direction, 0.0f)));
      b.cos_outer = std::cos(l.outer_cone_angle);
      b.sin_outer = std::sin(l.outer_cone_angle);
    }
    cones = cones || (b.spot && !b.everywhere);
    spheres.set(i, b, b.everywhere ? everything : screen_rect(b), uint32_t(i));
  }
  // Each tile's view-space box between its nearest and farthest visible depth.
  struct TileBox {
    bool visible = false;
    Box box;
    glm::vec3 center{0.0f};
    float radius = 0.0f;
  };
  std::vector<TileBox> boxes(tiles);
  const float *view_depth = gb.plane(Layer::Z, 0);
  // The geometry pass's depth bounds per block of pixels, when a tile is whole blocks; otherwise
  // every pixel of Z is read.
  const int block = gb.depth_block;
  const bool use_blocks = block > 0 && grid.tile % block == 0;
  const size_t blocks_x = use_blocks ? size_t((gb.width + block - 1) / block) : 0;
  // Bands of kBandRows tile rows: the depth bounds and view-space boxes of a band's tiles, then
  // (in a second pass) its spheres and each row's lists.
  constexpr size_t kBandRows = 4;
  const size_t bands = (size_t(grid.tiles_y) + kBandRows - 1) / kBandRows;
  const auto band_rows = [&](size_t band) {
    const size_t first = band * kBandRows;
    return std::pair(first, std::min(first + kBandRows, size_t(grid.tiles_y)) - 1);
  };
  const auto find_tile_boxes = [&](const tbb::blocked_range<size_t> &r) {
    std::vector<float> zmin(size_t(grid.tiles_x)), zmax(size_t(grid.tiles_x));
    std::vector<float> column_min(size_t(gb.width)), column_max(size_t(gb.width));
    for (size_t band = r.begin(); band != r.end(); ++band) {
      const auto [band_first, band_last] = band_rows(band);
      for (size_t ty = band_first; ty <= band_last; ++ty) {
        const int y0 = int(ty) * grid.tile, y1 = std::min(y0 + grid.tile, gb.height);
        constexpr float kInf = std::numeric_limits<float>::infinity();
        if (use_blocks) {
          // Each tile's blocks (those past the image's edge do not exist).
          const size_t by0 = size_t(y0 / block), by1 = size_t((y1 + block - 1) / block);
          for (int tx = 0; tx < grid.tiles_x; ++tx) {
            const size_t bx0 = size_t(tx * grid.tile / block),
                         bx1 = size_t((std::min((tx + 1) * grid.tile, gb.width) + block - 1) / block);
            float lo = kInf, hi = -kInf;
            for (size_t by = by0; by < by1; ++by)
              for (size_t bx = bx0; bx < bx1; ++bx) {
                lo = std::min(lo, gb.depth_block_min[by * blocks_x + bx]);
                hi = std::max(hi, gb.depth_block_max[by * blocks_x + bx]);
              }
            zmin[size_t(tx)] = lo;
            zmax[size_t(tx)] = hi;
          }
        } else {
          // The image rows in memory order into per-column bounds (element-wise, so it
          // vectorizes), then each tile's columns. Sky pixels hold depth +infinity (the clear
          // value): they lower no bound and raise none.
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
          for (int tx = 0; tx < grid.tiles_x; ++tx) {
            float lo = kInf, hi = -kInf;
            for (int x = tx * grid.tile; x < std::min((tx + 1) * grid.tile, gb.width); ++x) {
              lo = std::min(lo, column_min[size_t(x)]);
              hi = std::max(hi, column_max[size_t(x)]);
            }
            zmin[size_t(tx)] = lo;
            zmax[size_t(tx)] = hi;
          }
        }
        for (int tx = 0; tx < grid.tiles_x; ++tx) {
          if (!(zmin[size_t(tx)] <= zmax[size_t(tx)])) continue; // nothing visible: nothing to shade
          TileBox &tile = boxes[ty * size_t(grid.tiles_x) + size_t(tx)];
          // The tile's four corner rays between the two depths.
          const int x0 = tx * grid.tile, x1 = std::min(x0 + grid.tile, gb.width);
          for (int corner = 0; corner < 4; ++corner) {
            const float px = float((corner & 1) ? x1 : x0), py = float((corner & 2) ? y1 : y0);
            const float nx = 2.0f * px / float(gb.width) - 1.0f, ny = 1.0f - 2.0f * py / float(gb.height);
            // Two points of the corner's ray; NDC depths 0.25 and 0.75 are finite for finite,
            // infinite and reversed projections alike.
            const glm::vec3 a = unproject(nx, ny, 0.25f), b = unproject(nx, ny, 0.75f);
            for (float depth : {zmin[size_t(tx)], zmax[size_t(tx)]}) {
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
        }
      }
    }
  };
  tbb::parallel_for(tbb::blocked_range<size_t>(0, bands, 1), find_tile_boxes);
  std::vector<std::vector<uint32_t>> row_offsets(size_t(grid.tiles_y)), row_lists(size_t(grid.tiles_y));
  // The visible tiles of tile rows [row_first, row_last], as a span of columns and one box around
  // theirs: a light that misses the box misses each of the tiles.
  struct Region {
    int first, last; // no visible tile: last < 0
    Box box;
  };
  const auto region_of = [&](size_t row_first, size_t row_last) {
    Region region{grid.tiles_x, -1, {}};
    for (size_t ty = row_first; ty <= row_last; ++ty)
      for (int tx = 0; tx < grid.tiles_x; ++tx) {
        const TileBox &tb = boxes[ty * size_t(grid.tiles_x) + size_t(tx)];
        if (!tb.visible) continue;
        region.first = std::min(region.first, tx);
        region.last = std::max(region.last, tx);
        region.box.min = glm::min(region.box.min, tb.box.min);
        region.box.max = glm::max(region.box.max, tb.box.max);
      }
    return region;
  };
  // The spheres of `in` whose rectangle meets rows [row_first, row_last] and the region's span, and
  // that meet its box, in light order, padded to whole vectors; returns how many, unpadded.
  const auto keep_spheres = [&](const kernel::Spheres &in, size_t count, size_t row_first, size_t row_last,
                                const Region &region, SphereStorage &out) {
    out.resize(count);
    const size_t kept =
        kernel::filter_spheres(in, count, float(row_first), float(row_last), float(region.first), float(region.last),
                               glm::value_ptr(region.box.min), glm::value_ptr(region.box.max), out.at(0));
    out.pad(kept, whole_vectors(kept));
    return kept;
  };
  tbb::parallel_for(tbb::blocked_range<size_t>(0, bands, 1), [&](const tbb::blocked_range<size_t> &r) {
    SphereStorage band_spheres, candidates;
    for (size_t band = r.begin(); band != r.end(); ++band) {
      const auto [band_first, band_last] = band_rows(band);
      for (size_t ty = band_first; ty <= band_last; ++ty)
        row_offsets[ty].assign(size_t(grid.tiles_x) + 1, 0);
      const Region band_region = region_of(band_first, band_last);
      if (band_region.last < 0) continue; // nothing visible
      const size_t band_kept =
          keep_spheres(spheres.at(0), sphere_count, band_first, band_last, band_region, band_spheres);
      if (band_kept == 0) continue;
      // Each row's candidates are the band's spheres that meet the row's region; each visible tile
      // then tests all of them at once (the kernel keeps those whose rectangle holds the tile), so
      // its list comes out in light order.
      for (size_t ty = band_first; ty <= band_last; ++ty) {
        const Region region = region_of(ty, ty);
        if (region.last < 0) continue;
        const size_t kept = keep_spheres(band_spheres.at(0), whole_vectors(band_kept), ty, ty, region, candidates);
        if (kept == 0) continue;
        const size_t count = whole_vectors(kept);
        const size_t row = ty * size_t(grid.tiles_x);
        std::vector<uint32_t> &offsets = row_offsets[ty];
        std::vector<uint32_t> &list = row_lists[ty];
        size_t listed = 0;
        for (int tx = region.first; tx <= region.last; ++tx) {
          const TileBox &tb = boxes[row + size_t(tx)];
          if (tb.visible) {
            if (list.size() < listed + count) list.resize(std::max(2 * list.size(), listed + count));
            uint32_t *out = list.data() + listed;
            const size_t met = kernel::lights_meeting_box(candidates.at(0), count, float(tx),
                                                          glm::value_ptr(tb.box.min), glm::value_ptr(tb.box.max), out);
            // Spot lights keep only the tiles their cone meets (in place, order kept).
            const uint32_t *end =
                cones ? std::remove_if(out, out + met,
                                       [&](uint32_t i) {
                                         const LightBounds &b = bounds[i];
                                         return b.spot && !b.everywhere && !cone_meets_sphere(b, tb.center, tb.radius);
                                       })
                      : out + met;
            listed += size_t(end - out);
          }
          offsets[size_t(tx) + 1] = uint32_t(listed);
        }
        for (size_t tx = size_t(region.last) + 2; tx <= size_t(grid.tiles_x); ++tx)
          offsets[tx] = uint32_t(listed);
        list.resize(listed);
      }
    }
  });
  grid.visible.resize(tiles);
  for (size_t t = 0; t < tiles; ++t)
    grid.visible[t] = boxes[t].visible ? 1 : 0;
  grid.offsets.assign(tiles + 1, 0);
  for (size_t ty = 0; ty < size_t(grid.tiles_y); ++ty) {
    const uint32_t base = grid.offsets[ty * size_t(grid.tiles_x)];
    for (size_t tx = 0; tx < size_t(grid.tiles_x); ++tx)
      grid.offsets[ty * size_t(grid.tiles_x) + tx + 1] = base + row_offsets[ty][tx + 1];
    grid.lights.insert(grid.lights.end(), row_lists[ty].begin(), row_lists[ty].end());
  }
  return grid;
}

} // namespace dsr
