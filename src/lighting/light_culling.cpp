#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "dsr/lighting_pass.hpp"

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

bool sphere_meets_box(const glm::vec3 &c, float r, const Box &b) {
  const glm::vec3 nearest = glm::clamp(c, b.min, b.max);
  const glm::vec3 d = c - nearest;
  return glm::dot(d, d) <= r * r;
}

// Cone (apex, axis, half angle, length) against a sphere (Wronski 2016, "Cull that cone!").
bool cone_meets_sphere(const LightBounds &l, const glm::vec3 &center, float radius) {
  const glm::vec3 v = center - l.center;
  const float v2 = glm::dot(v, v), along = glm::dot(v, l.axis);
  const float closest = l.cos_outer * std::sqrt(std::max(v2 - along * along, 0.0f)) - along * l.sin_outer;
  return !(closest > radius || along > radius + l.radius || along < -radius);
}

} // namespace

LightGrid cull_lights(const GBuffer &gb, const Camera &camera, const std::vector<Light> &lights,
                      const LightingSettings &settings) {
  LightGrid grid;
  grid.tile = settings.tile;
  grid.tiles_x = (gb.width + grid.tile - 1) / grid.tile;
  grid.tiles_y = (gb.height + grid.tile - 1) / grid.tile;
  const size_t tiles = size_t(grid.tiles_x) * size_t(grid.tiles_y);
  std::vector<LightBounds> bounds(lights.size());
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
  }
  const glm::mat4 clip_to_view = glm::inverse(camera.projection);
  auto unproject = [&](float x, float y, float z) {
    const glm::vec4 p = clip_to_view * glm::vec4(x, y, z, 1.0f);
    return glm::vec3(p) / p.w;
  };
  // Each light's conservative rectangle of tiles, from its view-space bounding box projected to
  // the screen; tile rows then list the lights that may reach them, in light order, so a tile
  // tests only those. In perspective only the part of the box in front of the eye can reach a
  // visible point: the box is cut at half the near distance (visible points lie beyond the near
  // plane, up to rounding), and a light wholly behind that plane reaches no tile.
  struct TileRect {
    int x0, y0, x1, y1;
  };
  const TileRect everything{0, 0, grid.tiles_x - 1, grid.tiles_y - 1};
  const bool perspective = camera.type == ProjectionType::Perspective;
  std::vector<TileRect> rects(bounds.size(), everything);
  for (size_t i = 0; i < bounds.size(); ++i) {
    const LightBounds &b = bounds[i];
    TileRect &rect = rects[i];
    if (!b.everywhere) {
      const glm::vec3 box_min = b.center - b.radius;
      glm::vec3 box_max = b.center + b.radius;
      if (perspective) {
        const float cut = -0.5f * camera.znear;
        if (box_min.z > cut) {
          rect = {0, 0, -1, -1};
          continue;
        }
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
      rect = {std::max(0, to_tile(px0, grid.tiles_x)), std::max(0, to_tile(py0, grid.tiles_y)),
              std::min(grid.tiles_x - 1, to_tile(px1, grid.tiles_x)),
              std::min(grid.tiles_y - 1, to_tile(py1, grid.tiles_y))};
    }
  }
  // Each tile row's lights in light order (CSR by row).
  std::vector<uint32_t> row_start(size_t(grid.tiles_y) + 1, 0);
  for (const TileRect &rect : rects)
    for (int ty = rect.y0; ty <= rect.y1; ++ty)
      ++row_start[size_t(ty) + 1];
  std::partial_sum(row_start.begin(), row_start.end(), row_start.begin());
  std::vector<uint32_t> row_lights(row_start.back()), row_fill(row_start.begin(), row_start.end() - 1);
  for (size_t i = 0; i < rects.size(); ++i)
    for (int ty = rects[i].y0; ty <= rects[i].y1; ++ty)
      row_lights[row_fill[size_t(ty)]++] = uint32_t(i);
  // Each tile's view-space box between its nearest and farthest visible depth.
  struct TileBox {
    bool visible = false;
    Box box;
    glm::vec3 center{0.0f};
    float radius = 0.0f;
  };
  std::vector<TileBox> boxes(tiles);
  const float *view_depth = gb.plane(Layer::Z, 0);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, size_t(grid.tiles_y), 1), [&](const tbb::blocked_range<size_t> &r) {
    std::vector<float> zmin(size_t(grid.tiles_x)), zmax(size_t(grid.tiles_x));
    std::vector<float> column_min(size_t(gb.width)), column_max(size_t(gb.width));
    for (size_t ty = r.begin(); ty != r.end(); ++ty) {
      const int y0 = int(ty) * grid.tile, y1 = std::min(y0 + grid.tile, gb.height);
      // Whole image rows, in memory order, into per-column bounds (element-wise, so it
      // vectorizes), then each tile's columns. Sky pixels hold depth +infinity (the clear value):
      // they lower no bound and raise none.
      constexpr float kInf = std::numeric_limits<float>::infinity();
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
  });
  // Per tile row: each light tests only the tiles of its rectangle, lights in order, so every
  // tile's list comes out in light order; a stable sort by tile then makes the row's CSR lists.
  std::vector<std::vector<uint32_t>> row_offsets(size_t(grid.tiles_y)), row_lists(size_t(grid.tiles_y));
  tbb::parallel_for(tbb::blocked_range<size_t>(0, size_t(grid.tiles_y), 1), [&](const tbb::blocked_range<size_t> &r) {
    std::vector<std::pair<uint32_t, uint32_t>> hits; // (tile x, light)
    for (size_t ty = r.begin(); ty != r.end(); ++ty) {
      hits.clear();
      const size_t row = ty * size_t(grid.tiles_x);
      // The row's visible tiles, as a span and one box around theirs: a light that misses the
      // row's box misses each of its tiles.
      int first = grid.tiles_x, last = -1;
      Box row_box;
      for (int tx = 0; tx < grid.tiles_x; ++tx) {
        const TileBox &tb = boxes[row + size_t(tx)];
        if (!tb.visible) continue;
        first = std::min(first, tx);
        last = tx;
        row_box.min = glm::min(row_box.min, tb.box.min);
        row_box.max = glm::max(row_box.max, tb.box.max);
      }
      for (uint32_t k = row_start[ty]; k < row_start[ty + 1]; ++k) {
        const uint32_t i = row_lights[k];
        const LightBounds &b = bounds[i];
        if (!b.everywhere && !sphere_meets_box(b.center, b.radius, row_box)) continue;
        for (int tx = std::max(rects[i].x0, first); tx <= std::min(rects[i].x1, last); ++tx) {
          const TileBox &tb = boxes[row + size_t(tx)];
          if (!tb.visible) continue;
          const bool reaches = b.everywhere || (sphere_meets_box(b.center, b.radius, tb.box) &&
                                                (!b.spot || cone_meets_sphere(b, tb.center, tb.radius)));
          if (reaches) hits.emplace_back(uint32_t(tx), i);
        }
      }
      std::vector<uint32_t> &offsets = row_offsets[ty];
      offsets.assign(size_t(grid.tiles_x) + 1, 0);
      for (const auto &[tx, light] : hits)
        ++offsets[tx + 1];
      for (size_t tx = 0; tx < size_t(grid.tiles_x); ++tx)
        offsets[tx + 1] += offsets[tx];
      std::vector<uint32_t> &list = row_lists[ty];
      list.resize(hits.size());
      std::vector<uint32_t> cursor(offsets.begin(), offsets.end() - 1);
      for (const auto &[tx, light] : hits)
        list[cursor[tx]++] = light;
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
