#include "dsr/validate.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <nlohmann/json.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "dsr/geometry_pass.hpp"
#include "dsr/lighting_pass.hpp"
#include "dsr/lights.hpp"
#include "dsr/render.hpp"
#include "dsr/scene_info.hpp"
#include "dsr/stats.hpp"
#include "raytrace/ray_packets.hpp"
#include "surface/surface_writer.hpp"
#include "util/clock.hpp"

namespace dsr {

namespace {

constexpr double kFloatEpsilon = 1.0 / 16777216.0; // 2^-24, float32's unit roundoff
const LayerSet kComparedLayers{Layer::Z, Layer::P, Layer::N, Layer::Ng, Layer::Id};
// What both timed passes make: which surface each pixel sees (ids), its depth, position and
// geometric normal. N is left out of the timing: the rasterizer's is normal-mapped (texture
// filtering), the ray's is not, so timing it would not compare two ways of doing the same work.
const LayerSet kVisibilityLayers{Layer::Z, Layer::P, Layer::Ng, Layer::Id};
// A vertex snapped to 1/256 pixel moves by at most 1/512 pixel in x and in y.
constexpr double kSnapShift = 1.4142135623730951 / 512.0;

// atan2(|a x b|, a . b): accurate for nearly parallel vectors, where acos(a . b) is not.
double angle_deg(const glm::vec3 &a, const glm::vec3 &b) {
  const glm::dvec3 da(a), db(b);
  return std::atan2(glm::length(glm::cross(da, db)), glm::dot(da, db)) * 180.0 / kPi<double>;
}

// The ray-traced G-buffer: what the primary ray through each pixel centre hits.
struct RayBuffer {
  std::vector<uint32_t> instance, triangle;
  std::vector<glm::vec3> origin, direction, position, ng, barycentrics;
  std::vector<uint8_t> back_face;          // the ray hit the triangle's back
  std::vector<float> tfar;                 // the far plane along the ray
  std::vector<float> depth;                // view depth of the hit
  std::vector<float> depth_tolerance;      // relative, from the snapping shift and float rounding
  std::vector<float> normal_tolerance_deg; // for N; negative: N not compared (normal map)
};

uint64_t pixel_key(uint32_t instance, uint32_t triangle) { return uint64_t(instance) << 32 | triangle; }

bool material_is_textured(const Material &m) {
  return m.base_color.present() || m.metallic_roughness.present() || m.normal.present() || m.occlusion.present() ||
         m.emissive.present();
}

} // namespace

ValidationReport validate(const Scene &scene, const RenderSettings &settings, const RayScene &rays,
                          const std::vector<Light> *given_lights) {
  ValidationReport report;
  const int W = settings.width, H = settings.height;
  report.width = W;
  report.height = H;
  const size_t n = size_t(W) * size_t(H);
  const LayerSet compared = gbuffer_layers_needed(scene, lighting_inputs(settings.lighting) | kComparedLayers);
  check_render_memory(scene, settings, render_layers(scene, settings).gbuffer,
                      2 * 4 + 6 * 12 + 4 * 4 + 1); // and RayBuffer's planes
  const Camera camera = make_camera(scene, settings.camera, W, H);

  // Timed: the layers the timed ray pass below also makes, on a second frame with the memory in
  // place, as the ray pass has its buffers before it is timed. Only covered pixels are compared
  // and shaded, so the sky needs no clearing beyond Z and the ids.
  GBuffer gb;
  GeometryWorkspace workspace;
  GeometryCounters counters;
  const RasterParams raster = raster_params(settings);
  render_gbuffer(scene, camera, raster, kVisibilityLayers, gb, counters, &workspace, {});
  const double raster_cpu0 = process_cpu_ms();
  render_gbuffer(scene, camera, raster, kVisibilityLayers, gb, counters, &workspace, {});
  report.raster_cpu_ms = process_cpu_ms() - raster_cpu0;
  // Then with N and the material layers shading reads: the G-buffer that is compared.
  render_gbuffer(scene, camera, raster, compared, gb, counters, &workspace, {});

  // Rays through pixel centres, from the near plane to the far plane, unprojected in double.
  const glm::dmat4 clip_to_world = glm::inverse(glm::dmat4(camera.world_to_clip()));
  const double near_ndc = camera.reversed_z ? 1.0 : 0.0, far_ndc = camera.reversed_z ? 0.0 : 1.0;
  const auto unproject = [&](double x, double y, double z) {
    const glm::dvec4 p = clip_to_world * glm::dvec4(x, y, z, 1.0);
    return p;
  };
  const glm::mat4 world_to_clip = camera.world_to_clip();
  const bool orthographic = camera.type == ProjectionType::Orthographic;
  // World size of a pixel at unit depth (perspective) or anywhere (orthographic).
  const double pixel_size = 2.0 / (double(H) * double(camera.projection[1][1]));
  const glm::vec3 eye = camera.eye();

  RayBuffer rb;
  rb.instance.assign(n, kNoHit);
  rb.triangle.assign(n, kNoHit);
  rb.origin.assign(n, glm::vec3(0.0f));
  rb.direction.assign(n, glm::vec3(0.0f));
  rb.tfar.assign(n, 0.0f);
  rb.back_face.assign(n, 0);
  rb.position.assign(n, glm::vec3(0.0f));
  rb.ng.assign(n, glm::vec3(0.0f));
  rb.barycentrics.assign(n, glm::vec3(0.0f));
  rb.depth.assign(n, 0.0f);
  rb.depth_tolerance.assign(n, 0.0f);
  rb.normal_tolerance_deg.assign(n, 0.0f);
  // Not timed: the rays, unprojected in double so that the reference's own error stays far below
  // the tolerances. That precision is the check's need, not ray casting's (it cost about a third
  // of the timed ray pass when it was inside it).
  tbb::parallel_for(tbb::blocked_range<int>(0, H), [&](const tbb::blocked_range<int> &rows) {
    for (int y = rows.begin(); y != rows.end(); ++y)
      for (int x = 0; x < W; ++x) {
        const size_t i = size_t(y) * size_t(W) + size_t(x);
        const double nx = 2.0 * (x + 0.5) / W - 1.0, ny = 1.0 - 2.0 * (y + 0.5) / H;
        const glm::dvec4 a = unproject(nx, ny, near_ndc), b = unproject(nx, ny, 0.5);
        const glm::dvec3 origin = glm::dvec3(a) / a.w, dir = glm::normalize(glm::dvec3(b) / b.w - origin);
        const glm::dvec4 f = unproject(nx, ny, far_ndc);
        const double tfar = f.w != 0.0 ? glm::length(glm::dvec3(f) / f.w - origin) : HUGE_VAL;
        rb.origin[i] = glm::vec3(origin);
        rb.direction[i] = glm::vec3(dir);
        rb.tfar[i] = std::isfinite(tfar) ? float(tfar) : std::numeric_limits<float>::infinity();
      }
  });
  const double ray_cpu0 = process_cpu_ms();
  // Timed: Embree's primary rays in packets of 16 along a row (4x4 blocks measured no faster),
  // the hits' ids, depth, P and Ng, and the misses' ids and depth.
  tbb::parallel_for(tbb::blocked_range<int>(0, H), [&](const tbb::blocked_range<int> &rows) {
    HitPacket packet;
    for (int y = rows.begin(); y != rows.end(); ++y) {
      const size_t row = size_t(y) * size_t(W);
      for (int x0 = 0; x0 < W; x0 += 16) {
        for (int j = 0; j < 16; ++j) {
          packet.valid[j] = x0 + j < W ? -1 : 0;
          if (!packet.valid[j]) continue;
          const size_t i = row + size_t(x0 + j);
          for (int c = 0; c < 3; ++c) {
            packet.origin[c][j] = rb.origin[i][c];
            packet.direction[c][j] = rb.direction[i][c];
          }
          packet.tfar[j] = rb.tfar[i];
        }
        trace_nearest(rays, packet);
        for (int j = 0; j < 16; ++j) {
          if (!packet.valid[j]) continue;
          const size_t i = row + size_t(x0 + j);
          if (packet.instance[j] == kNoHit) { // written, as the geometry pass writes its sky's Z and ids
            rb.instance[i] = rb.triangle[i] = kNoHit;
            rb.depth[i] = 0.0f;
            continue;
          }
          const Instance &inst = scene.instances[packet.instance[j]];
          const Primitive &prim = scene.primitives[size_t(inst.primitive)];
          const uint32_t *t = prim.indices.data() + 3 * size_t(packet.triangle[j]);
          const glm::vec3 &dir = rb.direction[i];
          rb.instance[i] = packet.instance[j];
          rb.triangle[i] = packet.triangle[j];
          rb.barycentrics[i] = glm::vec3(1.0f - packet.u[j] - packet.v[j], packet.u[j], packet.v[j]);
          // The hit point from the ray itself; Ng with the geometry pass's formula, facing the ray.
          rb.position[i] = glm::vec3(glm::dvec3(rb.origin[i]) + double(packet.t[j]) * glm::dvec3(dir));
          rb.depth[i] = -(camera.world_to_camera * glm::vec4(rb.position[i], 1.0f)).z;
          rb.back_face[i] = glm::dot(safe_normalize(face_normal(prim, inst, t)), dir) > 0.0f;
          rb.ng[i] = geometric_normal(prim, inst, t, rb.back_face[i]);
        }
      }
    }
  });
  report.ray_cpu_ms = process_cpu_ms() - ray_cpu0;

  // Not timed: the tolerances.
  tbb::parallel_for(tbb::blocked_range<int>(0, H), [&](const tbb::blocked_range<int> &rows) {
    for (int y = rows.begin(); y != rows.end(); ++y)
      for (int x = 0; x < W; ++x) {
        const size_t i = size_t(y) * size_t(W) + size_t(x);
        if (rb.instance[i] == kNoHit) continue;
        const Instance &inst = scene.instances[rb.instance[i]];
        const Primitive &prim = scene.primitives[size_t(inst.primitive)];
        const Material &m = scene.material_of(prim);
        const uint32_t *t = prim.indices.data() + 3 * size_t(rb.triangle[i]);
        const glm::vec3 &ng = rb.ng[i], &dir = rb.direction[i];
        const bool back = rb.back_face[i];
        glm::vec3 vn[3] = {ng, ng, ng};
        if (!prim.normals.empty())
          for (int k = 0; k < 3; ++k)
            vn[k] = safe_normalize(inst.normal_matrix * prim.normals[t[k]]) * (back ? -1.0f : 1.0f);
        // Depth: the snapping shift moves the surface along the ray by shift * tan(angle); float32
        // rounding of the interpolated position is relative to |P| and the eye, not to the depth.
        const double d = double(rb.depth[i]);
        const double cos_angle = std::max(1e-3, std::abs(double(glm::dot(ng, dir))));
        const double tan_angle = std::sqrt(1.0 - cos_angle * cos_angle) / cos_angle;
        const double footprint = orthographic ? pixel_size : pixel_size * d;
        const double magnitude = double(glm::length(rb.position[i])) + double(glm::length(eye));
        rb.depth_tolerance[i] = float((kSnapShift * footprint * tan_angle + 64.0 * kFloatEpsilon * magnitude) / d);
        // N: the shift moves barycentrics by at most shift / (the triangle's smallest altitude in
        // pixels); N turns by at most that times the spread of its vertex normals.
        if (m.normal.present() && !prim.tangents.empty()) {
          rb.normal_tolerance_deg[i] = -1.0f;
        } else {
          glm::dvec2 s[3];
          bool projectable = true;
          for (int k = 0; k < 3; ++k) {
            const glm::vec4 c = world_to_clip * (inst.world * glm::vec4(prim.positions[t[k]], 1.0f));
            projectable = projectable && c.w > 0.0f;
            s[k] = glm::dvec2(c.x / c.w * 0.5 * W, c.y / c.w * 0.5 * H);
          }
          const double area2 = std::abs((s[1].x - s[0].x) * (s[2].y - s[0].y) - (s[1].y - s[0].y) * (s[2].x - s[0].x));
          const double longest =
              std::max({glm::length(s[1] - s[0]), glm::length(s[2] - s[1]), glm::length(s[0] - s[2])});
          const double altitude = longest > 0.0 ? area2 / longest : 0.0;
          const double spread = std::max({angle_deg(vn[0], vn[1]), angle_deg(vn[1], vn[2]), angle_deg(vn[2], vn[0])});
          rb.normal_tolerance_deg[i] =
              projectable && altitude > 0.0 ? float(2.0 * spread * kSnapShift / altitude + 1e-3) : 180.0f;
        }
      }
  });

  // The ray-traced G-buffer through the rasterizer's own writer at the ray's barycentrics and hit
  // point (textures at level 0: a ray has no screen derivatives), shaded like the rasterized one.
  GBuffer traced;
  traced.allocate(W, H, gb.layers, gb.reversed_z);
  constexpr int kNoFootprint = 1; // a ray's texture lookups are isotropic, at level 0
  const SurfaceWriter writer(scene, camera, gb.layers, raster.gbuffer_format, kNoFootprint, W, H, raster.sample,
                             gb.layers);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, n), [&](const tbb::blocked_range<size_t> &r) {
    GeometryCounters unused; // what the writer replaced is the rasterizer's to count
    for (size_t i = r.begin(); i != r.end(); ++i) {
      if (rb.instance[i] == kNoHit) {
        write_sky(writer, i, 1, traced);
        continue;
      }
      const SurfaceTriangle t = surface_triangle(writer, rb.instance[i], rb.triangle[i], rb.back_face[i]);
      const Interpolant ip{rb.barycentrics[i], glm::vec3(0.0f), glm::vec3(0.0f)};
      write_surface(writer, t, ip, &rb.position[i], int(i % size_t(W)), int(i / size_t(W)), i, traced, nullptr, unused);
    }
  });
  const LightList lights = resolve_lights(scene, camera, given_lights, settings.lights_mode);
  // Unshadowed: a shadow edge that moves by a pixel between the two would swamp what this
  // compares, the G-buffer values as shading sees them.
  ShadedImage raster_beauty, traced_beauty;
  LightingCounters lighting_counters;
  shade(scene, gb, camera, lights.lights, cull_lights(gb, camera, lights.lights, settings.lighting), nullptr,
        settings.lighting, raster_beauty, lighting_counters);
  shade(scene, traced, camera, lights.lights, cull_lights(traced, camera, lights.lights, settings.lighting), nullptr,
        settings.lighting, traced_beauty, lighting_counters);
  // Relative to the pixel's radiance, or to 1% of the image's brightest where the pixel is darker.
  float brightest = 0.0f;
  for (int c = 0; c < 3; ++c)
    for (float v : traced_beauty.rgba[size_t(c)])
      brightest = std::max(brightest, std::isfinite(v) ? v : 0.0f);
  const double floor = std::max(1e-6, 0.01 * double(brightest));

  // Classify each pixel and compare the agreeing ones.
  const auto raster_key = [&](int x, int y) {
    const size_t i = size_t(y) * size_t(W) + size_t(x);
    return gb.covered(i) ? pixel_key(gb.id[1][i], gb.id[0][i]) : ~uint64_t(0);
  };
  const auto ray_key = [&](int x, int y) {
    const size_t i = size_t(y) * size_t(W) + size_t(x);
    return rb.instance[i] != kNoHit ? pixel_key(rb.instance[i], rb.triangle[i]) : ~uint64_t(0);
  };
  const auto uniform_neighbourhood = [&](auto key, int x, int y) {
    const uint64_t centre = key(x, y);
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int nx = x + dx, ny = y + dy;
        if (nx >= 0 && ny >= 0 && nx < W && ny < H && key(nx, ny) != centre) return false;
      }
    return true;
  };
  uint64_t beauty_compared = 0;
  report.classes.assign(n, PixelClass::Agree);
  report.depth_error.assign(n, 0.0f);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const size_t i = size_t(y) * size_t(W) + size_t(x);
      const uint64_t r = raster_key(x, y), t = ray_key(x, y);
      if (r != t) {
        const bool edge = !uniform_neighbourhood(raster_key, x, y) || !uniform_neighbourhood(ray_key, x, y);
        report.classes[i] = edge ? PixelClass::Edge : PixelClass::Interior;
        ++(edge ? report.edge : report.interior);
        continue;
      }
      ++report.agree;
      if (r == ~uint64_t(0)) {
        ++report.both_sky;
        continue;
      }
      const double z_raster = gb.plane(Layer::Z, 0)[i], z_ray = rb.depth[i];
      const double depth_error = std::abs(z_raster - z_ray) / z_ray;
      report.depth_error[i] = float(depth_error);
      report.max_relative_depth_error = std::max(report.max_relative_depth_error, depth_error);
      if (depth_error > rb.depth_tolerance[i]) ++report.depth_over_tolerance;
      for (int c = 0; c < 3; ++c) {
        const double a = raster_beauty.rgba[size_t(c)][i], b = traced_beauty.rgba[size_t(c)][i];
        const double error = std::abs(a - b) / std::max(std::abs(b), floor);
        const bool textured = material_is_textured(
            scene.material_of(scene.primitives[size_t(scene.instances[rb.instance[i]].primitive)]));
        double &worst = textured ? report.max_beauty_relative_error_textured : report.max_beauty_relative_error;
        worst = std::max(worst, error);
        report.mean_beauty_relative_error += error;
      }
      ++beauty_compared;
      const glm::vec3 ng(gb.plane(Layer::Ng, 0)[i], gb.plane(Layer::Ng, 1)[i], gb.plane(Layer::Ng, 2)[i]);
      const double ng_angle = angle_deg(ng, rb.ng[i]);
      report.max_ng_angle_deg = std::max(report.max_ng_angle_deg, ng_angle);
      if (ng_angle > 1e-3) ++report.normal_over_tolerance; // the same triangle: the same formula
      if (rb.normal_tolerance_deg[i] < 0.0f) {
        ++report.n_not_compared;
        continue;
      }
      const glm::vec3 nr(gb.plane(Layer::N, 0)[i], gb.plane(Layer::N, 1)[i], gb.plane(Layer::N, 2)[i]);
      const glm::vec3 n_ray(traced.plane(Layer::N, 0)[i], traced.plane(Layer::N, 1)[i], traced.plane(Layer::N, 2)[i]);
      const double n_angle = angle_deg(nr, n_ray);
      report.max_n_angle_deg = std::max(report.max_n_angle_deg, n_angle);
      if (n_angle > rb.normal_tolerance_deg[i]) ++report.normal_over_tolerance;
    }
  report.mean_beauty_relative_error /= double(std::max<uint64_t>(1, 3 * beauty_compared));
  return report;
}

std::string ValidationReport::to_json() const {
  nlohmann::ordered_json j;
  j["width"] = width;
  j["height"] = height;
  j["pixels"] = {{"agree", agree}, {"agree_sky", both_sky}, {"edge", edge}, {"interior", interior}};
  j["max_relative_depth_error"] = max_relative_depth_error;
  j["max_ng_angle_deg"] = max_ng_angle_deg;
  j["max_n_angle_deg"] = max_n_angle_deg;
  j["depth_over_tolerance"] = depth_over_tolerance;
  j["normal_over_tolerance"] = normal_over_tolerance;
  j["n_not_compared_normal_mapped"] = n_not_compared;
  j["beauty"] = {{"max_relative_error", max_beauty_relative_error},
                 {"max_relative_error_textured", max_beauty_relative_error_textured},
                 {"mean_relative_error", mean_beauty_relative_error}};
  j["raster_cpu_ms"] = raster_cpu_ms;
  j["ray_cpu_ms"] = ray_cpu_ms;
  j["ray_over_raster"] = raster_cpu_ms > 0.0 ? ray_cpu_ms / raster_cpu_ms : 0.0;
  j["passed"] = passed();
  // Channel names, file names and glTF names need not be UTF-8: invalid bytes become U+FFFD.
  return j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace);
}

} // namespace dsr
