#include "raytrace/ray_packets.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <chrono>
#include <cstddef>
#include <limits>
#include <mutex>
#include <string>
#include <vector>

#include <embree3/rtcore.h>
#include <pmmintrin.h>
#include <x86intrin.h>
#include <xmmintrin.h>

#include "dsr/error.hpp"
#include "dsr/gbuffer.hpp"
#include "dsr/stats.hpp"
#include "texture/surface_textures.hpp"
#include "util/clock.hpp"

namespace dsr {

namespace {

// What the filters need to know about the primitive a candidate hit lies on.
struct PrimitiveInfo {
  const Scene *scene;
  const Primitive *prim;
  const Material *material;
  const std::vector<uint32_t> *instance_of_geometry; // top-level geomID -> id.inst
};

// The glTF alpha test at a hit (base color alpha, texture at level 0 for a ray), as the
// rasterizer's alpha test does it.
bool alpha_passes(const PrimitiveInfo &m, const RTCFilterFunctionNArguments *args, unsigned i) {
  const uint32_t tri = RTCHitN_primID(args->hit, args->N, i);
  const float u = RTCHitN_u(args->hit, args->N, i), v = RTCHitN_v(args->hit, args->N, i);
  const Interpolant ip{glm::vec3(1.0f - u - v, u, v), glm::vec3(0.0f), glm::vec3(0.0f)};
  const TextureContext tc{*m.scene, *m.prim, m.prim->indices.data() + 3 * size_t(tri), ip};
  return tc.base_color(*m.material).a >= m.material->alpha_cutoff;
}

void occlusion_filter(const RTCFilterFunctionNArguments *args) {
  const auto &m = *static_cast<const PrimitiveInfo *>(args->geometryUserPtr);
  for (unsigned i = 0; i < args->N; ++i)
    if (args->valid[i] == -1 && !alpha_passes(m, args, i)) args->valid[i] = 0;
}

// Shadow rays through transmissive BLEND surfaces collect each crossed surface's alpha per ray
// (deduplicated by instance and triangle) and go on; an alpha of 1 occludes.
struct Crossings {
  static constexpr int kMax = 64;
  struct Crossing {
    unsigned instance, triangle;
    float t, alpha;
  };
  std::array<std::array<Crossing, kMax>, 16> lists; // per lane
};

// A packet's context, without the lists: a light's contexts over a tile, reset for every call,
// then lie side by side in a few cache lines rather than 12 KB apart.
struct OcclusionContext {
  RTCIntersectContext base; // first: Embree passes &base to the filter
  std::array<int, 16> count{};
  Crossings *crossings = nullptr;
};

void transmittance_filter(const RTCFilterFunctionNArguments *args) {
  const auto &m = *static_cast<const PrimitiveInfo *>(args->geometryUserPtr);
  auto &context = *reinterpret_cast<OcclusionContext *>(args->context);
  for (unsigned i = 0; i < args->N; ++i) {
    if (args->valid[i] != -1) continue;
    const uint32_t tri = RTCHitN_primID(args->hit, args->N, i);
    const float u = RTCHitN_u(args->hit, args->N, i), v = RTCHitN_v(args->hit, args->N, i);
    const Interpolant ip{glm::vec3(1.0f - u - v, u, v), glm::vec3(0.0f), glm::vec3(0.0f)};
    const TextureContext tc{*m.scene, *m.prim, m.prim->indices.data() + 3 * size_t(tri), ip};
    const float alpha = std::clamp(tc.base_color(*m.material).a, 0.0f, 1.0f);
    const unsigned lane = RTCRayN_id(args->ray, args->N, i);
    const unsigned instance = RTCHitN_instID(args->hit, args->N, i, 0);
    int &count = context.count[lane];
    // More crossings than the list holds: treated as opaque (never silently lit).
    if (alpha >= 1.0f || count == Crossings::kMax) continue;
    args->valid[i] = 0;
    // One crossing per surface: Embree may report a triangle more than once, and a ray through
    // the edge two triangles of a mesh share meets both at the same distance.
    const float t = RTCRayN_tfar(args->ray, args->N, i);
    auto &list = context.crossings->lists[lane];
    if (std::none_of(list.begin(), list.begin() + count,
                     [&](const auto &c) { return c.instance == instance && (c.triangle == tri || c.t == t); }))
      list[size_t(count++)] = {instance, tri, t, alpha};
  }
}

// Rejects every hit: BLEND surfaces are invisible to primary rays (they are not in the G-buffer).
void reject_filter(const RTCFilterFunctionNArguments *args) {
  for (unsigned i = 0; i < args->N; ++i)
    args->valid[i] = 0;
}

float transmittance_of(OcclusionContext &context, int lane) {
  auto &list = context.crossings->lists[size_t(lane)];
  const int n = context.count[size_t(lane)];
  std::sort(list.begin(), list.begin() + n, [](const auto &a, const auto &b) { return a.alpha < b.alpha; });
  float t = 1.0f;
  for (int k = 0; k < n; ++k)
    t *= 1.0f - list[size_t(k)].alpha;
  return t;
}

// Primary rays carry their world-space directions, so that the filter can tell front from back
// faces whatever space Embree hands it the ray in.
struct PrimaryContext {
  RTCIntersectContext base; // first: Embree passes &base to the filter
  const float (*direction)[16];
};

// Primary visibility as the rasterizer has it: the alpha test, and back faces of single-sided
// materials culled. A face is front-facing when its normal (normal matrix times the counter-
// clockwise cross product, which mirrors account for) points against the ray.
void primary_filter(const RTCFilterFunctionNArguments *args) {
  const auto &m = *static_cast<const PrimitiveInfo *>(args->geometryUserPtr);
  const auto &context = *reinterpret_cast<const PrimaryContext *>(args->context);
  for (unsigned i = 0; i < args->N; ++i) {
    if (args->valid[i] != -1) continue;
    if (m.material->alpha_mode == AlphaMode::Mask && !alpha_passes(m, args, i)) {
      args->valid[i] = 0;
      continue;
    }
    if (m.material->double_sided) continue;
    const uint32_t tri = RTCHitN_primID(args->hit, args->N, i);
    const unsigned geometry = RTCHitN_instID(args->hit, args->N, i, 0);
    const Instance &inst = m.scene->instances[(*m.instance_of_geometry)[geometry]];
    const glm::vec3 n = face_normal(*m.prim, inst, m.prim->indices.data() + 3 * size_t(tri));
    const unsigned lane = RTCRayN_id(args->ray, args->N, i);
    const glm::vec3 dir(context.direction[0][lane], context.direction[1][lane], context.direction[2][lane]);
    if (glm::dot(n, dir) >= 0.0f) args->valid[i] = 0;
  }
}

// Embree asks for flush-to-zero and denormals-are-zero on every thread that traces. They are set
// around each Embree call only, so that the shading arithmetic elsewhere stays IEEE.
class FlushDenormals {
public:
  FlushDenormals() : saved_(_mm_getcsr()) { _mm_setcsr(saved_ | _MM_FLUSH_ZERO_ON | _MM_DENORMALS_ZERO_ON); }
  ~FlushDenormals() { _mm_setcsr(saved_); }
  FlushDenormals(const FlushDenormals &) = delete;
  FlushDenormals &operator=(const FlushDenormals &) = delete;

private:
  unsigned saved_;
};

// Embree sets tfar to -inf for an occluded ray. Compared as bits (-inf has one pattern), which
// GCC vectorizes over a packet's lanes where it keeps the float comparison scalar.
int32_t occluded_mark(float tfar) {
  return std::bit_cast<uint32_t>(tfar) == std::bit_cast<uint32_t>(-std::numeric_limits<float>::infinity());
}

} // namespace

struct RayScene::Impl {
  const Scene &scene;
  RTCDevice device = nullptr;
  RTCScene top = nullptr;
  std::vector<RTCScene> meshes;                        // one per primitive; nullptr when no instance uses it
  std::vector<PrimitiveInfo> info;                     // per primitive, the filters' user data
  std::vector<std::vector<glm::vec3>> padded_vertices; // copies for buffers without Embree's padding
  std::vector<uint32_t> instance_of_geometry;          // top-level geomID -> id.inst
  bool transmissive_blend = false;

  std::mutex error_mutex;
  std::string error; // the first Embree error, thrown after the call that raised it

  explicit Impl(const Scene &s) : scene(s) {}

  ~Impl() {
    for (RTCScene m : meshes)
      if (m) rtcReleaseScene(m);
    if (top) rtcReleaseScene(top);
    if (device) rtcReleaseDevice(device);
  }

  void throw_if_failed(const std::string &what) {
    std::lock_guard lock(error_mutex);
    if (!error.empty()) throw Error(scene.file.empty() ? "scene" : scene.file, "Embree (" + what + "): " + error);
  }
};

RayScene::RayScene(const Scene &scene, RaySceneStats &stats, bool transmissive_blend)
    : impl_(std::make_unique<Impl>(scene)) {
  const auto wall0 = std::chrono::steady_clock::now();
  const double cpu0 = process_cpu_ms();
  Impl &im = *impl_;
  im.transmissive_blend = transmissive_blend;
  im.device = rtcNewDevice(nullptr);
  if (!im.device)
    throw Error("Embree", "cannot create a device (error " + std::to_string(rtcGetDeviceError(nullptr)) + ")");
  rtcSetDeviceErrorFunction(
      im.device,
      [](void *user, RTCError code, const char *message) {
        auto &impl = *static_cast<Impl *>(user);
        std::lock_guard lock(impl.error_mutex);
        if (impl.error.empty()) impl.error = "error " + std::to_string(int(code)) + ": " + (message ? message : "");
      },
      &im);

  // One Embree mesh per primitive that an opaque or alpha-MASK instance uses (or BLEND, transmissive).
  std::vector<bool> used(scene.primitives.size(), false);
  for (const Instance &inst : scene.instances)
    if (transmissive_blend ||
        scene.material_of(scene.primitives[size_t(inst.primitive)]).alpha_mode != AlphaMode::Blend)
      used[size_t(inst.primitive)] = true;
  im.meshes.assign(scene.primitives.size(), nullptr);
  im.info.resize(scene.primitives.size());
  for (size_t p = 0; p < scene.primitives.size(); ++p) {
    if (!used[p]) continue;
    const Primitive &prim = scene.primitives[p];
    RTCGeometry g = rtcNewGeometry(im.device, RTC_GEOMETRY_TYPE_TRIANGLE);
    // Embree reads the last vertex with a 16-byte load: it may share dsr's vertex storage only
    // when the allocation extends past the last vertex.
    if (prim.positions.capacity() > prim.positions.size()) {
      rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, prim.positions.data(), 0,
                                 sizeof(glm::vec3), prim.positions.size());
      ++stats.shared_vertex_buffers;
    } else {
      auto &copy = im.padded_vertices.emplace_back();
      copy.reserve(prim.positions.size() + 1);
      copy.assign(prim.positions.begin(), prim.positions.end());
      rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, copy.data(), 0, sizeof(glm::vec3),
                                 copy.size());
      ++stats.copied_vertex_buffers;
    }
    rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, prim.indices.data(), 0,
                               3 * sizeof(uint32_t), prim.triangle_count());
    const Material &m = scene.material_of(prim);
    im.info[p] = {&scene, &prim, &m, &im.instance_of_geometry};
    rtcSetGeometryUserData(g, &im.info[p]);
    if (m.alpha_mode == AlphaMode::Blend) {
      rtcSetGeometryOccludedFilterFunction(g, transmittance_filter);
      rtcSetGeometryIntersectFilterFunction(g, reject_filter);
    } else {
      if (m.alpha_mode == AlphaMode::Mask) rtcSetGeometryOccludedFilterFunction(g, occlusion_filter);
      if (m.alpha_mode == AlphaMode::Mask || !m.double_sided) rtcSetGeometryIntersectFilterFunction(g, primary_filter);
    }
    rtcCommitGeometry(g);
    im.meshes[p] = rtcNewScene(im.device);
    rtcSetSceneFlags(im.meshes[p], RTC_SCENE_FLAG_ROBUST);
    rtcAttachGeometry(im.meshes[p], g);
    rtcReleaseGeometry(g);
    rtcCommitScene(im.meshes[p]);
  }

  im.top = rtcNewScene(im.device);
  rtcSetSceneFlags(im.top, RTC_SCENE_FLAG_ROBUST);
  for (size_t i = 0; i < scene.instances.size(); ++i) {
    const Instance &inst = scene.instances[i];
    RTCScene mesh = im.meshes[size_t(inst.primitive)];
    if (!mesh) continue;
    RTCGeometry g = rtcNewGeometry(im.device, RTC_GEOMETRY_TYPE_INSTANCE);
    rtcSetGeometryInstancedScene(g, mesh);
    rtcSetGeometryTransform(g, 0, RTC_FORMAT_FLOAT4X4_COLUMN_MAJOR, &inst.world[0][0]);
    rtcCommitGeometry(g);
    const unsigned id = rtcAttachGeometry(im.top, g);
    rtcReleaseGeometry(g);
    if (im.instance_of_geometry.size() <= id) im.instance_of_geometry.resize(id + 1, kNoHit);
    im.instance_of_geometry[id] = uint32_t(i);
    stats.triangles += scene.primitives[size_t(inst.primitive)].triangle_count();
  }
  rtcCommitScene(im.top);
  im.throw_if_failed("building the scene");
  stats.build_cpu_ms += process_cpu_ms() - cpu0;
  stats.build_wall_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - wall0).count();
}

RayScene::~RayScene() = default;

bool RayScene::transmissive_blend() const { return impl_->transmissive_blend; }

// OcclusionPacket begins with an RTCRay16, field for field.
static_assert(offsetof(OcclusionPacket, origin) == offsetof(RTCRay16, org_x) &&
              offsetof(OcclusionPacket, origin[1]) == offsetof(RTCRay16, org_y) &&
              offsetof(OcclusionPacket, origin[2]) == offsetof(RTCRay16, org_z) &&
              offsetof(OcclusionPacket, tnear) == offsetof(RTCRay16, tnear) &&
              offsetof(OcclusionPacket, direction) == offsetof(RTCRay16, dir_x) &&
              offsetof(OcclusionPacket, direction[1]) == offsetof(RTCRay16, dir_y) &&
              offsetof(OcclusionPacket, direction[2]) == offsetof(RTCRay16, dir_z) &&
              offsetof(OcclusionPacket, time) == offsetof(RTCRay16, time) &&
              offsetof(OcclusionPacket, tfar) == offsetof(RTCRay16, tfar) &&
              offsetof(OcclusionPacket, mask) == offsetof(RTCRay16, mask) &&
              offsetof(OcclusionPacket, id) == offsetof(RTCRay16, id) &&
              offsetof(OcclusionPacket, flags) == offsetof(RTCRay16, flags) &&
              offsetof(OcclusionPacket, valid) == sizeof(RTCRay16) && alignof(RTCRay16) <= 64);

uint64_t trace_occlusion(const RayScene &rays, std::span<OcclusionPacket *const> packets, bool as_packet) {
  const RayScene::Impl &impl = rays.impl();
  // One context per packet: the transmittance filter keeps each lane's crossings in it. Kept per
  // thread, with their crossing lists.
  thread_local std::vector<OcclusionContext> contexts;
  thread_local std::vector<Crossings> crossings;
  if (contexts.size() < packets.size()) {
    contexts.resize(packets.size());
    crossings.resize(packets.size());
    for (size_t k = 0; k < packets.size(); ++k)
      contexts[k].crossings = &crossings[k];
  }
  for (size_t k = 0; k < packets.size(); ++k) {
    rtcInitIntersectContext(&contexts[k].base);
    contexts[k].count.fill(0);
  }
  uint64_t ticks = 0;
  if (as_packet) {
    FlushDenormals ftz;
    const uint64_t start = __rdtsc();
    for (size_t k = 0; k < packets.size(); ++k)
      rtcOccluded16(packets[k]->valid, impl.top, &contexts[k].base, reinterpret_cast<RTCRay16 *>(packets[k]));
    ticks = __rdtsc() - start;
  } else {
    FlushDenormals ftz;
    for (size_t k = 0; k < packets.size(); ++k) {
      OcclusionPacket &p = *packets[k];
      for (int i = 0; i < 16; ++i) {
        if (!p.valid[i]) continue;
        RTCRay ray{p.origin[0][i],    p.origin[1][i], p.origin[2][i], p.tnear[i], p.direction[0][i], p.direction[1][i],
                   p.direction[2][i], p.time[i],      p.tfar[i],      p.mask[i],  p.id[i],           p.flags[i]};
        const uint64_t start = __rdtsc();
        rtcOccluded1(impl.top, &contexts[k].base, &ray);
        ticks += __rdtsc() - start;
        p.tfar[i] = ray.tfar; // as rtcOccluded16 leaves it
      }
    }
  }
  for (size_t k = 0; k < packets.size(); ++k) {
    OcclusionPacket &p = *packets[k];
    OcclusionContext &context = contexts[k];
    // Branch-free: vector passes over the lanes, the first into a local array (stores through
    // the packet's uint8_t could alias every other member). Not unrolled: GCC 12 unrolls these
    // 16-lane loops completely before its loop vectorizer sees them, and leaves them scalar.
    int crossed = 0;
    int32_t occluded[16];
#pragma GCC unroll 1
    for (int i = 0; i < 16; ++i) {
      occluded[i] = int32_t(p.valid[i] != 0) & occluded_mark(p.tfar[i]);
      crossed |= context.count[size_t(i)];
    }
#pragma GCC unroll 1
    for (int i = 0; i < 16; ++i)
      p.occluded[i] = uint8_t(occluded[i]);
    std::fill_n(p.transmittance, 16, 1.0f);
    for (int i = 0; crossed && i < 16; ++i)
      if (!p.occluded[i] && context.count[size_t(i)] > 0) p.transmittance[i] = transmittance_of(context, i);
  }
  return ticks;
}

void trace_nearest(const RayScene &rays, HitPacket &p) {
  const RayScene::Impl &impl = rays.impl();
  RTCRayHit16 rh;
  for (int i = 0; i < 16; ++i) {
    rh.ray.org_x[i] = p.origin[0][i];
    rh.ray.org_y[i] = p.origin[1][i];
    rh.ray.org_z[i] = p.origin[2][i];
    rh.ray.dir_x[i] = p.direction[0][i];
    rh.ray.dir_y[i] = p.direction[1][i];
    rh.ray.dir_z[i] = p.direction[2][i];
    rh.ray.tnear[i] = 0.0f;
    rh.ray.tfar[i] = p.tfar[i];
    rh.ray.time[i] = 0.0f;
    rh.ray.mask[i] = 0xFFFFFFFFu;
    rh.ray.id[i] = unsigned(i);
    rh.ray.flags[i] = 0;
    rh.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0][i] = RTC_INVALID_GEOMETRY_ID;
  }
  PrimaryContext context;
  rtcInitIntersectContext(&context.base);
  context.direction = p.direction;
  {
    FlushDenormals ftz;
    rtcIntersect16(p.valid, impl.top, &context.base, &rh);
  }
  for (int i = 0; i < 16; ++i) {
    const unsigned inst = rh.hit.instID[0][i];
    const bool hit = p.valid[i] && inst != RTC_INVALID_GEOMETRY_ID;
    p.instance[i] = hit ? impl.instance_of_geometry[inst] : kNoHit;
    p.triangle[i] = hit ? rh.hit.primID[i] : kNoHit;
    p.t[i] = hit ? rh.ray.tfar[i] : 0.0f;
    p.u[i] = hit ? rh.hit.u[i] : 0.0f;
    p.v[i] = hit ? rh.hit.v[i] : 0.0f;
  }
}

} // namespace dsr
