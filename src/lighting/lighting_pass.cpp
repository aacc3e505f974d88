#include <algorithm>
#include <cmath>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "dsr/lighting_pass.hpp"

namespace dsr {

LayerSet lighting_inputs(const LightingSettings &settings) {
  LayerSet in{Layer::Z,         Layer::P,        Layer::N,        Layer::Albedo,
              Layer::Roughness, Layer::Metallic, Layer::Emission, Layer::Id};
  if (settings.ambient != glm::vec3(0.0f)) in.insert(Layer::Occlusion);
  return in;
}

namespace {

PunctualLight<float> to_punctual(const Light &l) {
  PunctualLight<float> p;
  p.type = l.type == LightType::Directional ? PunctualType::Directional
           : l.type == LightType::Spot      ? PunctualType::Spot
                                            : PunctualType::Point;
  p.color = l.color;
  p.intensity = l.intensity;
  p.range = l.range.value_or(0.0f);
  p.position = l.position;
  p.direction = l.direction;
  p.cos_inner = std::cos(l.inner_cone_angle);
  p.cos_outer = std::cos(l.outer_cone_angle);
  return p;
}

glm::vec3 read3(const GBuffer &gb, Layer layer, size_t i) {
  return {gb.plane(layer, 0)[i], gb.plane(layer, 1)[i], gb.plane(layer, 2)[i]};
}

struct TileCounters {
  uint64_t pixels = 0, evaluations = 0, nonfinite = 0;
};

} // namespace

void shade(const Scene &scene, const GBuffer &gb, const Camera &camera, const std::vector<Light> &lights,
           const LightGrid &grid, const LightingSettings &settings, ShadedImage &out, LightingCounters &counters) {
  out.width = gb.width;
  out.height = gb.height;
  const size_t n = gb.pixel_count();
  // Sized, not cleared: every pixel is written below, sky pixels with zeros.
  for (auto &plane : out.rgba)
    plane.resize(n);
  for (int c = 0; c < 3; ++c) {
    out.diffuse[size_t(c)].resize(settings.split_layers ? n : 0);
    out.specular[size_t(c)].resize(settings.split_layers ? n : 0);
  }
  out.lights.resize(settings.lights_layer ? n : 0);

  std::vector<PunctualLight<float>> punctual;
  punctual.reserve(lights.size());
  for (const Light &l : lights)
    punctual.push_back(to_punctual(l));
  const glm::mat4 camera_to_world = glm::inverse(camera.world_to_camera);
  const glm::vec3 eye(camera_to_world[3]);
  const glm::vec3 backward = glm::normalize(glm::vec3(camera_to_world[2]));
  const bool orthographic = camera.type == ProjectionType::Orthographic;
  const bool ambient = settings.ambient != glm::vec3(0.0f);

  const size_t tiles = size_t(grid.tiles_x) * size_t(grid.tiles_y);
  std::vector<TileCounters> tile_counters(tiles);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, tiles, 1), [&](const tbb::blocked_range<size_t> &r) {
    for (size_t t = r.begin(); t != r.end(); ++t) {
      TileCounters &tc = tile_counters[t];
      const uint32_t *list = grid.lights.data() + grid.offsets[t];
      const uint32_t list_size = grid.offsets[t + 1] - grid.offsets[t];
      const int x0 = int(t % size_t(grid.tiles_x)) * grid.tile, y0 = int(t / size_t(grid.tiles_x)) * grid.tile;
      const int x1 = std::min(x0 + grid.tile, gb.width), y1 = std::min(y0 + grid.tile, gb.height);
      for (int y = y0; y < y1; ++y)
        for (int x = x0; x < x1; ++x) {
          const size_t i = size_t(y) * size_t(gb.width) + size_t(x);
          if (!gb.covered(i)) { // sky: nothing to shade
            for (auto &plane : out.rgba)
              plane[i] = 0.0f;
            for (int c = 0; c < 3 && settings.split_layers; ++c)
              out.diffuse[size_t(c)][i] = out.specular[size_t(c)][i] = 0.0f;
            if (settings.lights_layer) out.lights[i] = 0u;
            continue;
          }
          ++tc.pixels;
          const Material &m = scene.material(gb.id[2][i]);
          const glm::vec3 base = read3(gb, Layer::Albedo, i);
          BrdfValue<float> sum;
          if (m.unlit) {
            sum.diffuse = base; // KHR_materials_unlit: the base color is the result
          } else {
            SurfaceSample<float> s;
            s.position = read3(gb, Layer::P, i);
            s.normal = read3(gb, Layer::N, i);
            s.to_eye = orthographic ? backward : glm::normalize(eye - s.position);
            s.base_color = base;
            s.metallic = gb.plane(Layer::Metallic, 0)[i];
            s.perceptual_roughness = gb.plane(Layer::Roughness, 0)[i];
            for (uint32_t k = 0; k < list_size; ++k) {
              const LightContribution<float> c = evaluate_light(s, punctual[list[k]], settings.mix);
              sum.diffuse += c.radiance.diffuse;
              sum.specular += c.radiance.specular;
              tc.nonfinite += c.nonfinite;
            }
            tc.evaluations += list_size;
            if (gb.layers.contains(Layer::Emission)) sum.diffuse += read3(gb, Layer::Emission, i);
            if (ambient)
              sum.diffuse += settings.ambient * gb.plane(Layer::Occlusion, 0)[i] * (base * (1.0f - s.metallic));
          }
          const glm::vec3 total = sum.total();
          for (int c = 0; c < 3; ++c) {
            out.rgba[size_t(c)][i] = total[c];
            if (settings.split_layers) {
              out.diffuse[size_t(c)][i] = sum.diffuse[c];
              out.specular[size_t(c)][i] = sum.specular[c];
            }
          }
          out.rgba[3][i] = 1.0f;
          if (settings.lights_layer) out.lights[i] = m.unlit ? 0u : list_size;
        }
    }
  });

  counters.lights_total = lights.size();
  uint64_t lit_tiles = 0, listed = 0;
  for (size_t t = 0; t < tiles; ++t) {
    const TileCounters &tc = tile_counters[t];
    counters.pixels_shaded += tc.pixels;
    counters.pixel_light_evaluations += tc.evaluations;
    counters.nonfinite_replaced += tc.nonfinite;
    if (tc.pixels == 0) continue;
    const uint64_t size = grid.offsets[t + 1] - grid.offsets[t];
    ++lit_tiles;
    listed += size;
    counters.lights_per_tile_max = std::max(counters.lights_per_tile_max, size);
  }
  counters.lights_per_tile_avg = lit_tiles ? double(listed) / double(lit_tiles) : 0.0;
}

} // namespace dsr
