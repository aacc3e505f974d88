// Shadow maps: the light cameras (a spot's cone, a point light's six faces, a directional light's
// box around the view), their depth-only passes, and the filtered comparison of a lookup.
#include "dsr/shadow_maps.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>

#include <glm/gtc/matrix_transform.hpp>

#include "dsr/error.hpp"
#include "dsr/geometry_pass.hpp"
#include "moment_maps.hpp"

namespace dsr {

namespace {

constexpr int kMinMapSize = 16, kMaxMapSize = 16384;
constexpr int kMaxPcfSize = 15;
constexpr float kMaxPrefilterSigma = 16.0f; // texels: at most 97 taps a pass
constexpr int kMaxCascades = 8;
// Receiver-plane bias: the most window depth taken off for the texels around a tap (MJP's Shadows
// sample's min(fractionalSamplingError, 0.01)).
constexpr float kMaxFractionalSamplingBias = 0.01f;
// A perspective map's near plane, as a fraction of its far plane (the light's range, or the
// farthest corner of the scene's bounds): a receiver nearer the light than that is never shadowed.
constexpr float kNearOverFar = 1e-3f;
// A spot map's field of view is the outer cone's (2 * outer angle), at most this: a wider cone
// needs more than one map. Radians (170 degrees).
constexpr float kMaxSpotFov = 170.0f * std::numbers::pi_v<float> / 180.0f;
// A directional map's depth range reaches this fraction of the scene's extent beyond the bounds:
// casters on the bounds are not clipped by its near or far plane.
constexpr float kDirectionalDepthMargin = 0.01f;

// The up vector of a light camera looking along `forward`: world +Y, or -Z when forward is
// nearly vertical (the same rule as a command-line camera).
glm::vec3 light_up(const glm::vec3 &forward) {
  return std::abs(forward.y) > 0.99f ? glm::vec3(0.0f, 0.0f, -1.0f) : glm::vec3(0.0f, 1.0f, 0.0f);
}

Camera perspective_view(const glm::vec3 &eye, const glm::vec3 &forward, const glm::vec3 &up, float fov, float zfar) {
  Camera c;
  c.world_to_camera = glm::lookAt(eye, eye + forward, up);
  c.znear = zfar * kNearOverFar;
  c.zfar = zfar;
  c.projection = perspective_d3d(fov, 1.0f, c.znear, c.zfar, false);
  c.source = "shadow map";
  return c;
}

// The distance from `p` to the farthest corner of `b`.
float farthest_corner(const Bounds &b, const glm::vec3 &p) {
  float d = 0.0f;
  for (int i = 0; i < 8; ++i)
    d = std::max(
        d, glm::length(glm::vec3(i & 1 ? b.max.x : b.min.x, i & 2 ? b.max.y : b.min.y, i & 4 ? b.max.z : b.min.z) - p));
  return d;
}

float light_far(const Light &light, const Bounds &scene) {
  const float reach = farthest_corner(scene, light.position);
  return light.range ? std::min(*light.range, reach) : reach;
}

// The render camera's view depths of the scene's bounds, within its near and far planes: where its
// frustum is cut for the directional maps (the empty depths before and behind the scene, and an
// infinite or distant far plane, would spread them over nothing).
glm::vec2 view_depth_range(const Camera &view, const Bounds &scene) {
  float nearest = std::numeric_limits<float>::infinity(), farthest = 0.0f;
  for (int i = 0; i < 8; ++i) {
    const glm::vec3 corner(i & 1 ? scene.max.x : scene.min.x, i & 2 ? scene.max.y : scene.min.y,
                           i & 4 ? scene.max.z : scene.min.z);
    const float depth = -(view.world_to_camera * glm::vec4(corner, 1.0f)).z;
    nearest = std::min(nearest, depth);
    farthest = std::max(farthest, depth);
  }
  const float near = std::max(view.znear, 0.0f);
  const float far = std::max(std::min(farthest, view.zfar), near);
  return {std::clamp(nearest, near, far), far};
}

// The eight world-space corners of the slice of the view's frustum between view depths d0 and d1.
std::array<glm::vec3, 8> frustum_slice_corners(const Camera &view, float d0, float d1) {
  const glm::mat4 to_view = glm::inverse(view.projection);
  const glm::mat4 to_world = glm::inverse(view.world_to_camera);
  const float near_ndc = view.reversed_z ? 1.0f : 0.0f;
  std::array<glm::vec3, 8> out;
  for (int i = 0; i < 4; ++i) {
    const glm::vec4 h = to_view * glm::vec4(i & 1 ? 1.0f : -1.0f, i & 2 ? 1.0f : -1.0f, near_ndc, 1.0f);
    const glm::vec3 near_point = glm::vec3(h) / h.w;
    const auto at = [&](float d) {
      return view.type == ProjectionType::Perspective ? near_point * (d / -near_point.z)
                                                      : glm::vec3(near_point.x, near_point.y, -d);
    };
    out[size_t(i)] = glm::vec3(to_world * glm::vec4(at(d0), 1.0f));
    out[size_t(i) + 4] = glm::vec3(to_world * glm::vec4(at(d1), 1.0f));
  }
  return out;
}

// A directional light's orthographic camera for the view-frustum slice `corners`: its x-y box the
// slice's in the light's frame, within the scene's bounds, or, stabilized, a square around the
// slice's bounding sphere (radius rounded up to 1/16) with its centre snapped to whole texels; its
// depth range the scene's bounds along the light.
Camera directional_view(const Light &light, const std::array<glm::vec3, 8> &corners, const Bounds &scene,
                        const ShadowMapSettings &settings) {
  const glm::vec3 forward = glm::normalize(light.direction);
  const glm::mat4 frame = glm::lookAt(glm::vec3(0.0f), forward, light_up(forward));
  Bounds slice, world;
  for (const glm::vec3 &p : corners)
    slice.extend(glm::vec3(frame * glm::vec4(p, 1.0f)));
  for (int i = 0; i < 8; ++i)
    world.extend(glm::vec3(frame * glm::vec4(i & 1 ? scene.max.x : scene.min.x, i & 2 ? scene.max.y : scene.min.y,
                                             i & 4 ? scene.max.z : scene.min.z, 1.0f)));
  glm::vec2 centre, half;
  if (settings.stabilize_cascades) {
    glm::vec3 mean(0.0f);
    for (const glm::vec3 &p : corners)
      mean += p / 8.0f;
    float radius = 0.0f;
    for (const glm::vec3 &p : corners)
      radius = std::max(radius, glm::length(p - mean));
    radius = std::max(std::ceil(radius * 16.0f) / 16.0f, 1.0f / 16.0f);
    const float texel = 2.0f * radius / float(settings.size);
    centre = glm::round(glm::vec2(frame * glm::vec4(mean, 1.0f)) / texel) * texel;
    half = glm::vec2(radius);
  } else {
    const glm::vec2 lo = glm::max(glm::vec2(slice.min), glm::vec2(world.min));
    const glm::vec2 hi = glm::max(glm::min(glm::vec2(slice.max), glm::vec2(world.max)), lo);
    centre = 0.5f * (lo + hi);
    half = glm::max(0.5f * (hi - lo), glm::vec2(1e-6f));
  }
  const float margin = kDirectionalDepthMargin * glm::length(world.max - world.min);
  // The eye on the box's centre line, above the scene's nearest point to the light.
  const glm::vec3 eye_in_frame(centre, world.max.z + margin);
  Camera c;
  c.type = ProjectionType::Orthographic;
  c.world_to_camera = glm::translate(glm::mat4(1.0f), -eye_in_frame) * frame;
  c.znear = 0.0f;
  c.zfar = (world.max.z - world.min.z) + 2.0f * margin;
  c.projection = orthographic_d3d(half.x, half.y, c.znear, c.zfar, false);
  c.source = "shadow map";
  return c;
}

// The six faces of a point light, as Direct3D's cube faces: forward and up of +X, -X, +Y, -Y, +Z, -Z.
constexpr std::array<std::array<glm::vec3, 2>, 6> kCubeFaces = {{
    {glm::vec3(1, 0, 0), glm::vec3(0, 1, 0)},
    {glm::vec3(-1, 0, 0), glm::vec3(0, 1, 0)},
    {glm::vec3(0, 1, 0), glm::vec3(0, 0, -1)},
    {glm::vec3(0, -1, 0), glm::vec3(0, 0, 1)},
    {glm::vec3(0, 0, 1), glm::vec3(0, 1, 0)},
    {glm::vec3(0, 0, -1), glm::vec3(0, 1, 0)},
}};

// A light's map cameras, and a directional light's cascade depths.
struct LightCameras {
  std::vector<Camera> cameras;
  std::vector<float> cascade_depths;
};

LightCameras light_cameras(const Light &light, const Camera &view, const Bounds &scene,
                           const ShadowMapSettings &settings, ShadowMapCounters &counters) {
  switch (light.type) {
  case LightType::Directional: {
    LightCameras out;
    const glm::vec2 depths = view_depth_range(view, scene);
    out.cascade_depths = cascade_splits(depths.x, depths.y, settings.cascades, settings.cascade_lambda);
    for (size_t i = 0; i + 1 < out.cascade_depths.size(); ++i)
      out.cameras.push_back(directional_view(
          light, frustum_slice_corners(view, out.cascade_depths[i], out.cascade_depths[i + 1]), scene, settings));
    return out;
  }
  case LightType::Spot: {
    float fov = 2.0f * light.outer_cone_angle;
    if (fov > kMaxSpotFov) {
      fov = kMaxSpotFov;
      ++counters.cones_narrowed;
    }
    const glm::vec3 forward = glm::normalize(light.direction);
    return {{perspective_view(light.position, forward, light_up(forward), fov, light_far(light, scene))}, {}};
  }
  case LightType::Point: {
    LightCameras out;
    for (const auto &[forward, up] : kCubeFaces) {
      Camera face =
          perspective_view(light.position, forward, up, 0.5f * std::numbers::pi_v<float>, light_far(light, scene));
      // Mirrored in x: a Direct3D cube face's texel layout is left-handed (face +X: u along -Z,
      // v along -Y), the right-handed view's mirror image.
      face.world_to_camera = glm::scale(glm::mat4(1.0f), glm::vec3(-1.0f, 1.0f, 1.0f)) * face.world_to_camera;
      out.cameras.push_back(face);
    }
    return out;
  }
  }
  return {};
}

void check(const ShadowMapSettings &s) {
  if (s.size < kMinMapSize || s.size > kMaxMapSize)
    throw Error("shadow_map.size", "must be within 16..16384 texels, not " + std::to_string(s.size));
  if (s.filter == ShadowFilter::Pcf && (s.pcf_size < 3 || s.pcf_size > kMaxPcfSize || s.pcf_size % 2 == 0))
    throw Error("shadow_map.pcf_size", "must be odd, 3..15, not " + std::to_string(s.pcf_size));
  if (s.filter == ShadowFilter::Optimized && s.pcf_size != 3 && s.pcf_size != 5 && s.pcf_size != 7)
    throw Error("shadow_map.pcf_size", "must be 3, 5 or 7 for the optimized filter, not " + std::to_string(s.pcf_size));
  if (s.filter == ShadowFilter::Poisson && !(s.filter_radius > 0.0f && s.filter_radius <= 64.0f))
    throw Error("shadow_map.filter_radius", "must be within (0, 64] texels");
  if (s.filter == ShadowFilter::Poisson && s.poisson_taps != 16 && s.poisson_taps != 64)
    throw Error("shadow_map.poisson_taps", "must be 16 or 64, not " + std::to_string(s.poisson_taps));
  if (!std::isfinite(s.normal_offset) || s.normal_offset < 0.0f)
    throw Error("shadow_map.normal_offset", "must be a finite number >= 0 (texels)");
  for (float b : {s.bias.constant, s.bias.slope_scaled, s.bias.clamp})
    if (!std::isfinite(b)) throw Error("shadow_map.bias", "must be finite");
  if (s.cascades < 1 || s.cascades > kMaxCascades)
    throw Error("shadow_map.cascades", "must be within 1..8, not " + std::to_string(s.cascades));
  if (!(s.cascade_lambda >= 0.0f && s.cascade_lambda <= 1.0f))
    throw Error("shadow_map.cascade_lambda", "must be within [0, 1]");
  if (s.receiver_plane_bias && is_moment_filter(s.filter))
    throw Error("shadow_map.receiver_plane_bias", "applies to the comparison filters, not to a moment filter");
  if (!is_moment_filter(s.filter)) return;
  const MomentSettings &m = s.moments;
  if (!(m.prefilter_sigma >= 0.0f && m.prefilter_sigma <= kMaxPrefilterSigma))
    throw Error("shadow_map.moments.prefilter_sigma", "must be within [0, 16] texels");
  if (!(std::isfinite(m.min_depth_deviation) && m.min_depth_deviation >= 0.0f))
    throw Error("shadow_map.moments.min_depth_deviation", "must be a finite number >= 0");
  if (!(m.light_bleeding_reduction >= 0.0f && m.light_bleeding_reduction < 1.0f))
    throw Error("shadow_map.moments.light_bleeding_reduction", "must be within [0, 1)");
  const glm::vec2 c = evsm_exponents(m);
  const float limit = evsm_exponent_limit(m.format);
  if (!(c.x > 0.0f && c.y > 0.0f && c.x <= limit && c.y <= limit))
    throw Error("shadow_map.moments.evsm_exponents",
                "must be within (0, " + std::string(m.format == MomentFormat::Float16 ? "5.54" : "42") +
                    "] for this moment format (its squared warp must fit)");
  if (!(m.msm_moment_bias >= 0.0f && m.msm_moment_bias <= 1.0f))
    throw Error("shadow_map.moments.msm_moment_bias", "must be within [0, 1]");
  if (!std::isfinite(m.msm_depth_bias)) throw Error("shadow_map.moments.msm_depth_bias", "must be finite");
}

bool is_point(const LightShadowMaps &maps) { return !maps.directional && maps.views.size() == kCubeFaces.size(); }

// A point light's face of `position`: the major axis of the direction from the light (ties to X,
// then Y, as Direct3D's cube addressing).
size_t face_of(const LightShadowMaps &maps, const glm::vec3 &position) {
  const glm::vec3 d = position - maps.position, a = glm::abs(d);
  if (a.x >= a.y && a.x >= a.z) return d.x >= 0.0f ? 0 : 1;
  if (a.y >= a.z) return d.y >= 0.0f ? 2 : 3;
  return d.z >= 0.0f ? 4 : 5;
}

// The cascade of a receiver at view depth `depth`: the first whose far end is at or past it (the
// last beyond them all).
size_t cascade_of(const LightShadowMaps &maps, float depth) {
  const std::vector<float> &d = maps.cascade_depths;
  size_t i = 0;
  while (i + 2 < d.size() && depth > d[i + 1])
    ++i;
  return i;
}

size_t view_index(const ShadowMaps &maps, const LightShadowMaps &light_maps, const glm::vec3 &position) {
  if (is_point(light_maps)) return face_of(light_maps, position);
  if (light_maps.cascade_depths.size() > 2)
    return cascade_of(light_maps, glm::dot(maps.view_depth, glm::vec4(position, 1.0f)));
  return 0;
}

// The texels a lookup reads: those of view `view` of a light, a texel past the view's edge
// clamped to the edge (address mode CLAMP) or, in a point light's cube map, read from the face its
// direction falls in (Direct3D's seamless cube filtering).
struct TexelSource {
  const LightShadowMaps &light;
  size_t view;
  bool cube;

  // The view and the offset in its planes of texel (x, y).
  std::pair<const ShadowMapView *, size_t> texel(int x, int y) const {
    const ShadowMapView &m = light.views[view];
    const int last = m.size - 1;
    if (cube && (x < 0 || x > last || y < 0 || y > last)) {
      // The texel centre's direction from the light: the face's camera looks along -Z at 90
      // degrees, so NDC (s, t) is the camera-space direction (s, t, -1).
      const float s = 2.0f * (float(x) + 0.5f) / float(m.size) - 1.0f,
                  t = 1.0f - 2.0f * (float(y) + 0.5f) / float(m.size);
      const glm::vec3 direction = glm::transpose(glm::mat3(m.camera.world_to_camera)) * glm::vec3(s, t, -1.0f);
      const ShadowMapView &g = light.views[face_of(light, light.position + direction)];
      const glm::vec4 clip = g.world_to_clip * glm::vec4(light.position + direction, 1.0f);
      const int gx = std::clamp(int(std::floor((clip.x / clip.w * 0.5f + 0.5f) * float(g.size))), 0, last);
      const int gy = std::clamp(int(std::floor((0.5f - clip.y / clip.w * 0.5f) * float(g.size))), 0, last);
      return {&g, size_t(gy) * size_t(g.size) + size_t(gx)};
    }
    return {&m, size_t(std::clamp(y, 0, last)) * size_t(m.size) + size_t(std::clamp(x, 0, last))};
  }
};

// The depth a filter's tap compares: the receiver's, plus the receiver plane's gradient (zero
// without receiver-plane bias) times the tap's offset in texels from the point the shader measures
// it from.
struct TapDepth {
  float z = 0.0f;
  glm::vec2 gradient{0.0f};
  float at(float du, float dv) const { return z + gradient.x * du + gradient.y * dv; }
};

// 1 when the receiver's depth passes COMPARISON_LESS_EQUAL against texel (x, y).
float compare(const TexelSource &src, int x, int y, float depth) {
  const auto [m, i] = src.texel(x, y);
  return depth <= m->depth[i] ? 1.0f : 0.0f;
}

// The 2 x 2 texels around texel coordinates (u, v) and the point's bilinear weights over them.
struct BilinearFootprint {
  int x = 0, y = 0;     // the top-left texel
  float fx = 0, fy = 0; // the weights of the right column and of the bottom row
};
BilinearFootprint bilinear_footprint(float u, float v) {
  const float x0 = std::floor(u - 0.5f), y0 = std::floor(v - 0.5f);
  return {int(x0), int(y0), u - 0.5f - x0, v - 0.5f - y0};
}

// SampleCmp's bilinear comparison at texel coordinates (u, v): the 2 x 2 texels around the point
// compared, then weighted bilinearly.
float bilinear_compare(const TexelSource &src, float u, float v, float depth) {
  const BilinearFootprint f = bilinear_footprint(u, v);
  const float top = compare(src, f.x, f.y, depth) * (1.0f - f.fx) + compare(src, f.x + 1, f.y, depth) * f.fx;
  const float bottom = compare(src, f.x, f.y + 1, depth) * (1.0f - f.fx) + compare(src, f.x + 1, f.y + 1, depth) * f.fx;
  return top * (1.0f - f.fy) + bottom * f.fy;
}

// A moment map's channels sampled bilinearly at (u, v), as Sample with a linear filter (no mips).
glm::vec4 bilinear_moments(const TexelSource &src, float u, float v) {
  const BilinearFootprint f = bilinear_footprint(u, v);
  const auto corner = [&](int x, int y) {
    const auto [m, i] = src.texel(x, y);
    glm::vec4 value(0.0f);
    for (size_t c = 0; c < m->moments.size(); ++c)
      value[int(c)] = m->moments[c][i];
    return value;
  };
  const glm::vec4 top = corner(f.x, f.y) * (1.0f - f.fx) + corner(f.x + 1, f.y) * f.fx;
  const glm::vec4 bottom = corner(f.x, f.y + 1) * (1.0f - f.fx) + corner(f.x + 1, f.y + 1) * f.fx;
  return top * (1.0f - f.fy) + bottom * f.fy;
}

// One axis of The Witness's optimized PCF: the taps' offsets from the base texel corner and their
// weights, for the fraction s of the point past it (Castano 2013, as in MJP's Shadows sample).
struct OptimizedTaps {
  std::array<float, 4> offset{}, weight{};
  int count = 0;
  float total = 0.0f; // the weights' sum over one axis: 4, 12, -52
};
OptimizedTaps optimized_taps(int size, float s) {
  switch (size) {
  case 3: return {{(2 - s) / (3 - 2 * s) - 1, s / (1 + 2 * s) + 1}, {3 - 2 * s, 1 + 2 * s}, 2, 4.0f};
  case 5:
    return {{(3 - 2 * s) / (4 - 3 * s) - 2, (3 + s) / 7, s / (1 + 3 * s) + 2}, {4 - 3 * s, 7, 1 + 3 * s}, 3, 12.0f};
  default:
    return {{(4 * s - 5) / (5 * s - 6) - 3, (4 * s - 16) / (11 * s - 28) - 1, -(7 * s + 5) / -(11 * s + 17) + 1,
             -s / -(5 * s + 1) + 3},
            {5 * s - 6, 11 * s - 28, -(11 * s + 17), -(5 * s + 1)},
            4,
            -52.0f};
  }
}

// The taps' offsets are measured from the nearest texel corner's centre, as MJP's sample does.
float optimized_pcf(const TexelSource &m, int size, float u, float v, const TapDepth &depth) {
  const float base_u = std::floor(u + 0.5f), base_v = std::floor(v + 0.5f);
  const OptimizedTaps across = optimized_taps(size, u + 0.5f - base_u), down = optimized_taps(size, v + 0.5f - base_v);
  float sum = 0.0f;
  for (int j = 0; j < down.count; ++j)
    for (int i = 0; i < across.count; ++i)
      sum += across.weight[size_t(i)] * down.weight[size_t(j)] *
             bilinear_compare(m, base_u - 0.5f + across.offset[size_t(i)], base_v - 0.5f + down.offset[size_t(j)],
                              depth.at(across.offset[size_t(i)], down.offset[size_t(j)]));
  return sum / (across.total * down.total);
}

// The mean of the bilinear comparisons at the points of `disc`, `radius` texels, turned by `angle`.
template <size_t N>
float poisson_pcf(const TexelSource &m, const std::array<glm::vec2, N> &disc, float radius, float angle, float u,
                  float v, const TapDepth &depth) {
  const float c = std::cos(angle), s = std::sin(angle);
  float lit = 0.0f;
  for (const glm::vec2 &d : disc) {
    const float du = radius * (c * d.x - s * d.y), dv = radius * (s * d.x + c * d.y);
    lit += bilinear_compare(m, u + du, v + dv, depth.at(du, dv));
  }
  return lit / float(N);
}

} // namespace

float interleaved_gradient_noise(int x, int y) {
  const float inner = 0.06711056f * float(x) + 0.00583715f * float(y);
  const float scaled = 52.9829189f * (inner - std::floor(inner));
  return scaled - std::floor(scaled);
}

size_t shadow_map_view_count(const std::vector<Light> &lights, const ShadowMapSettings &settings) {
  size_t n = 0;
  for (const Light &l : lights)
    n += l.type == LightType::Point         ? kCubeFaces.size()
         : l.type == LightType::Directional ? size_t(std::max(settings.cascades, 1))
                                            : 1;
  return n;
}

ShadowMaps render_shadow_maps(const Scene &scene, const Camera &view, const std::vector<Light> &lights,
                              const ShadowMapSettings &settings, ShadowMapCounters &counters) {
  check(settings);
  ShadowMaps maps{settings, {}, {}};
  maps.lights.resize(lights.size());
  // Row 2 of world_to_camera, negated: -z in the camera's frame, the depth cascades are split by.
  for (int c = 0; c < 4; ++c)
    maps.view_depth[c] = -view.world_to_camera[c][2];
  if (scene.triangle_count() == 0) return maps;
  RasterParams params;
  params.width = params.height = settings.size;
  params.cull_back_faces = false;
  params.depth_bias = settings.bias;
  GeometryWorkspace workspace;
  for (size_t l = 0; l < lights.size(); ++l) {
    LightShadowMaps &light_maps = maps.lights[l];
    light_maps.position = lights[l].position;
    light_maps.direction = glm::normalize(lights[l].direction);
    light_maps.directional = lights[l].type == LightType::Directional;
    LightCameras cameras = light_cameras(lights[l], view, scene.bounds, settings, counters);
    light_maps.cascade_depths = std::move(cameras.cascade_depths);
    for (const Camera &camera : cameras.cameras) {
      ShadowMapView &map = light_maps.views.emplace_back();
      map.camera = camera;
      map.world_to_clip = camera.world_to_clip();
      map.clip_to_world = glm::mat4(glm::inverse(glm::dmat4(map.world_to_clip)));
      map.size = settings.size;
      GeometryCounters pass;
      render_depth(scene, camera, params, settings.format, map.depth, pass, &workspace);
      if (is_moment_filter(settings.filter)) build_moment_map(map, settings);
      ++counters.maps_rendered;
      counters.texels_covered += pass.pixels_covered;
      counters.triangles_binned += pass.triangles_binned;
      counters.samples_alpha_discarded += pass.samples_alpha_discarded;
    }
  }
  return maps;
}

namespace {

// The filtered lookup of a receiver at `position` in view `index` of `light_maps` (for a point
// light, the face of the receiver once moved by the normal offset); `covered` false and 1 returned
// outside the map, nearer than its near plane or beyond its far plane.
float look_up(const ShadowMaps &maps, const LightShadowMaps &light_maps, size_t index, const glm::vec3 &position,
              const glm::vec3 &normal, glm::ivec2 pixel, bool &covered) {
  covered = false;
  const ShadowMapSettings &s = maps.settings;
  glm::vec3 p = position;
  if (s.normal_offset > 0.0f) {
    // One texel's world size at the receiver: 2 w / (P[1][1] size), w its depth from a perspective
    // light (1 for an orthographic one).
    const ShadowMapView &at = light_maps.views[index];
    const float w = light_maps.directional ? 1.0f : std::abs((at.world_to_clip * glm::vec4(position, 1.0f)).w);
    const float texel = 2.0f * w / (at.camera.projection[1][1] * float(at.size));
    const glm::vec3 to_light = light_maps.directional ? -light_maps.direction : light_maps.position - position;
    const glm::vec3 n = glm::dot(normal, to_light) < 0.0f ? -normal : normal; // the side facing the light
    p += n * (s.normal_offset * texel);
  }
  const bool point = is_point(light_maps);
  const TexelSource src{light_maps, point ? face_of(light_maps, p) : index,
                        point && s.point_layout == PointShadowLayout::Cube};
  const ShadowMapView &m = light_maps.views[src.view];
  const glm::vec4 clip = m.world_to_clip * glm::vec4(p, 1.0f);
  if (!(clip.w > 0.0f)) return 1.0f;
  const glm::vec3 ndc = glm::vec3(clip) / clip.w;
  if (!(ndc.z >= 0.0f && ndc.z <= 1.0f)) return 1.0f; // nearer than the near plane or beyond the far
  // Texel space: u along +x, v down the rows, texel centres at half-integers.
  const float u = (ndc.x * 0.5f + 0.5f) * float(m.size), v = (0.5f - ndc.y * 0.5f) * float(m.size);
  // A point light's faces hold every direction: one on a face's edge (u or v = size) is the face's.
  if (!point && !(u >= 0.0f && u < float(m.size) && v >= 0.0f && v < float(m.size))) return 1.0f;
  covered = true;
  const float z = ndc.z;
  TapDepth tap{z};
  if (s.receiver_plane_bias) {
    tap.gradient = receiver_plane_depth_gradient(m, p, normal);
    // The 2 x 2 texels a tap compares are up to a texel from it along each axis.
    tap.z -= std::min(std::abs(tap.gradient.x) + std::abs(tap.gradient.y), kMaxFractionalSamplingBias);
  }
  switch (s.filter) {
  case ShadowFilter::Hard: return compare(src, int(u), int(v), tap.z);
  case ShadowFilter::Bilinear: return bilinear_compare(src, u, v, tap.z);
  case ShadowFilter::Vsm:
  case ShadowFilter::Evsm2:
  case ShadowFilter::Evsm4:
  case ShadowFilter::Msm: return moment_visibility(s, bilinear_moments(src, u, v), moment_depth(m.camera, z));
  case ShadowFilter::Optimized: return optimized_pcf(src, s.pcf_size, u, v, tap);
  case ShadowFilter::Poisson: {
    constexpr float kTwoPi = 2.0f * std::numbers::pi_v<float>;
    const float angle = s.rotate_per_pixel ? kTwoPi * interleaved_gradient_noise(pixel.x, pixel.y) : 0.0f;
    return s.poisson_taps == 64 ? poisson_pcf(src, kPoissonDisk64, s.filter_radius, angle, u, v, tap)
                                : poisson_pcf(src, kPoissonDisk16, s.filter_radius, angle, u, v, tap);
  }
  case ShadowFilter::Pcf: {
    const int h = s.pcf_size / 2, ix = int(u), iy = int(v);
    float lit = 0.0f;
    for (int dy = -h; dy <= h; ++dy)
      for (int dx = -h; dx <= h; ++dx)
        lit += compare(src, ix + dx, iy + dy, tap.at(float(dx), float(dy)));
    return lit / float(s.pcf_size * s.pcf_size);
  }
  }
  return 1.0f;
}

} // namespace

glm::vec2 receiver_plane_depth_gradient(const ShadowMapView &map, const glm::vec3 &position, const glm::vec3 &normal) {
  // The plane (n, -n.p) in clip space is transpose(clip_to_world) times it; on the divided point
  // (x, y, z, 1) it gives z = -(a x + b y + d) / c, and u = (x + 1) size / 2, v = (1 - y) size / 2.
  const glm::vec4 plane(normal, -glm::dot(normal, position));
  const glm::vec4 clip_plane = glm::transpose(map.clip_to_world) * plane;
  const float ndc_per_texel = 2.0f / float(map.size);
  return {-clip_plane.x / clip_plane.z * ndc_per_texel, clip_plane.y / clip_plane.z * ndc_per_texel};
}

size_t shadow_map_view_index(const ShadowMaps &maps, size_t light, const glm::vec3 &position) {
  const LightShadowMaps &light_maps = maps.lights[light];
  return light_maps.views.empty() ? 0 : view_index(maps, light_maps, position);
}

float shadow_map_visibility(const ShadowMaps &maps, size_t light, const glm::vec3 &position, const glm::vec3 &normal,
                            glm::ivec2 pixel) {
  const LightShadowMaps &light_maps = maps.lights[light];
  if (light_maps.views.empty()) return 1.0f;
  bool covered = false;
  return look_up(maps, light_maps, view_index(maps, light_maps, position), position, normal, pixel, covered);
}

CascadeSeamLookup next_cascade_visibility(const ShadowMaps &maps, size_t light, const glm::vec3 &position,
                                          const glm::vec3 &normal, glm::ivec2 pixel) {
  const LightShadowMaps &light_maps = maps.lights[light];
  const std::vector<float> &d = light_maps.cascade_depths;
  if (d.size() < 3) return {};
  const float depth = glm::dot(maps.view_depth, glm::vec4(position, 1.0f));
  const size_t i = cascade_of(light_maps, depth);
  if (i + 2 >= d.size() || depth < d[i + 1] - kCascadeSeamBand * (d[i + 1] - d[i])) return {};
  CascadeSeamLookup seam;
  seam.next = look_up(maps, light_maps, i + 1, position, normal, pixel, seam.near_seam);
  return seam;
}

std::vector<float> cascade_splits(float near, float far, int count, float lambda) {
  std::vector<float> d(size_t(count) + 1);
  for (int i = 0; i <= count; ++i) {
    const float t = float(i) / float(count);
    const float uniform = near + (far - near) * t;
    d[size_t(i)] = near > 0.0f ? lambda * near * std::pow(far / near, t) + (1.0f - lambda) * uniform : uniform;
  }
  d.front() = near;
  d.back() = far;
  return d;
}

} // namespace dsr
