#include <algorithm>
#include <cmath>
#include <limits>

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
  // the screen (the whole screen when the box reaches the near plane); tile rows then list the
  // lights that may reach them, in light order, so a tile tests only those.
  struct TileRect {
    int x0, y0, x1, y1;
  };
  const TileRect everything{0, 0, grid.tiles_x - 1, grid.tiles_y - 1};
  std::vector<std::vector<uint32_t>> row_lights(size_t(grid.tiles_y));
  std::vector<TileRect> rects(bounds.size(), everything);
  for (size_t i = 0; i < bounds.size(); ++i) {
    const LightBounds &b = bounds[i];
    TileRect &rect = rects[i];
    if (!b.everywhere && b.center.z + b.radius < -camera.znear) {
      glm::vec2 lo(std::numeric_limits<float>::infinity()), hi(-std::numeric_limits<float>::infinity());
      for (int corner = 0; corner < 8; ++corner) {
        const glm::vec3 p =
            b.center + b.radius * glm::vec3((corner & 1) ? 1 : -1, (corner & 2) ? 1 : -1, (corner & 4) ? 1 : -1);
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
    for (int ty = rect.y0; ty <= rect.y1; ++ty)
      row_lights[size_t(ty)].push_back(uint32_t(i));
  }
  std::vector<std::vector<uint32_t>> lists(tiles);
  const float *view_depth = gb.plane(Layer::Z, 0);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, tiles, 1), [&](const tbb::blocked_range<size_t> &r) {
    for (size_t t = r.begin(); t != r.end(); ++t) {
      const int x0 = int(t % size_t(grid.tiles_x)) * grid.tile, y0 = int(t / size_t(grid.tiles_x)) * grid.tile;
      const int x1 = std::min(x0 + grid.tile, gb.width), y1 = std::min(y0 + grid.tile, gb.height);
      float zmin = std::numeric_limits<float>::infinity(), zmax = -zmin;
      for (int y = y0; y < y1; ++y)
        for (int x = x0; x < x1; ++x) {
          const size_t i = size_t(y) * size_t(gb.width) + size_t(x);
          if (!gb.covered(i)) continue;
          zmin = std::min(zmin, view_depth[i]);
          zmax = std::max(zmax, view_depth[i]);
        }
      if (!(zmin <= zmax)) continue; // nothing visible: nothing to shade
      // The tile's view-space box: its four corner rays between the two depths.
      Box box;
      for (int corner = 0; corner < 4; ++corner) {
        const float px = float((corner & 1) ? x1 : x0), py = float((corner & 2) ? y1 : y0);
        const float nx = 2.0f * px / float(gb.width) - 1.0f, ny = 1.0f - 2.0f * py / float(gb.height);
        // Two points of the corner's ray; NDC depths 0.25 and 0.75 are finite for finite,
        // infinite and reversed projections alike.
        const glm::vec3 a = unproject(nx, ny, 0.25f), b = unproject(nx, ny, 0.75f);
        for (float depth : {zmin, zmax}) {
          // The point of the ray a + s (b - a) at view depth -z = depth.
          const float s = (-depth - a.z) / (b.z - a.z);
          const glm::vec3 p = a + s * (b - a);
          box.min = glm::min(box.min, p);
          box.max = glm::max(box.max, p);
        }
      }
      // Slack for the float rounding of the corners: a tile must never lose a light that reaches it.
      const glm::vec3 slack = 1e-4f * (glm::abs(box.min) + glm::abs(box.max)) + 1e-6f;
      box.min -= slack;
      box.max += slack;
      const glm::vec3 box_center = 0.5f * (box.min + box.max);
      const float box_radius = 0.5f * glm::length(box.max - box.min);
      const int tx = int(t % size_t(grid.tiles_x));
      for (uint32_t i : row_lights[t / size_t(grid.tiles_x)]) {
        if (tx < rects[i].x0 || tx > rects[i].x1) continue;
        const LightBounds &b = bounds[i];
        const bool reaches = b.everywhere || (sphere_meets_box(b.center, b.radius, box) &&
                                              (!b.spot || cone_meets_sphere(b, box_center, box_radius)));
        if (reaches) lists[t].push_back(i);
      }
    }
  });
  grid.offsets.assign(tiles + 1, 0);
  for (size_t t = 0; t < tiles; ++t)
    grid.offsets[t + 1] = grid.offsets[t] + uint32_t(lists[t].size());
  grid.lights.reserve(grid.offsets.back());
  for (const auto &list : lists)
    grid.lights.insert(grid.lights.end(), list.begin(), list.end());
  return grid;
}

} // namespace dsr
