#include "geometry/setup.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <numeric>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "dsr/error.hpp"
#include "geometry/clip.hpp"
#include "util/clock.hpp"

namespace dsr {

namespace {

constexpr uint32_t kMaxPixelsPerSide = 16384;

int64_t floor_div(int64_t a, int64_t b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }
int64_t ceil_div(int64_t a, int64_t b) { return -floor_div(-a, b); }

// One pass's setup: what every triangle of it reads, and the vertex arrays it fills.
struct Setup {
  const Scene &scene;
  const Camera &camera;
  PassKind kind;
  bool cull_back_faces;
  GuardBand guard;
  glm::mat4 world_to_clip;
  GeometryWorkspace::Buffers &work;
  Bins &bins;
  // Pixel column / row -> tile column / row: binning divides by the tile size twice per triangle
  // otherwise (MetalRoughSpheres: 4 ms of a 41 ms setup).
  std::vector<uint16_t> tile_column, tile_row;
  std::vector<size_t> vertex_base; // first vertex of each visible instance in work.clip

  bool outside_frustum(const Bounds &b) const {
    if (b.empty()) return true;
    uint16_t all = 0xFFFF;
    for (int i = 0; i < 8; ++i) {
      const glm::vec3 corner((i & 1) ? b.max.x : b.min.x, (i & 2) ? b.max.y : b.min.y, (i & 4) ? b.max.z : b.min.z);
      all &= outcode(world_to_clip * glm::vec4(corner, 1.0f), guard);
    }
    return (all & kViewportBits) != 0 && !(all & kNonFinite);
  }

  // Frustum culling by world bounds; alpha BLEND left to the forward pass (or drawn only by it).
  void select_instances() {
    GeometryCounters &counters = bins.counters;
    counters.instances_total = scene.instances.size();
    for (size_t i = 0; i < scene.instances.size(); ++i) {
      const Instance &inst = scene.instances[i];
      const Primitive &prim = scene.primitives[size_t(inst.primitive)];
      const Material &m = scene.material_of(prim);
      const bool blend = m.alpha_mode == AlphaMode::Blend;
      if (blend != (kind == PassKind::Blend)) {
        if (blend) ++counters.blend_primitives_deferred;
        continue;
      }
      counters.triangles_submitted += prim.triangle_count();
      if (outside_frustum(inst.world_bounds)) {
        ++counters.instances_culled;
        counters.triangles_culled += prim.triangle_count();
        continue;
      }
      bins.visible.push_back({&inst, &prim, &m, uint32_t(i),
                              prim.material >= 0 ? uint32_t(prim.material) : kDefaultMaterialId,
                              world_to_clip * inst.world, m.textured()});
    }
    // Back to front by the view depth of the bounds' centre (camera looks down -Z), ties in
    // submission order: the draw order of a renderer that sorts its transparent objects.
    if (kind != PassKind::Blend) return;
    std::vector<uint32_t> order(bins.visible.size());
    std::iota(order.begin(), order.end(), 0u);
    auto view_z = [&](uint32_t v) {
      const Bounds &b = bins.visible[v].inst->world_bounds;
      return (camera.world_to_camera * glm::vec4(0.5f * (b.min + b.max), 1.0f)).z;
    };
    std::stable_sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) { return view_z(a) < view_z(b); });
    bins.object_rank.resize(bins.visible.size());
    for (uint32_t r = 0; r < order.size(); ++r)
      bins.object_rank[order[r]] = r;
  }

  // Projects a clip-space vertex inside the guard band and the depth range to the window, and
  // snaps it to 1/256 pixel.
  WindowVertex to_window(const glm::vec4 &clip) const {
    const float half_w = 0.5f * float(bins.view.width), half_h = 0.5f * float(bins.view.height);
    const float inv_w = 1.0f / clip.w;
    const float wx = (clip.x * inv_w) * half_w + half_w;
    const float wy = half_h - (clip.y * inv_w) * half_h;
    return {int32_t(std::nearbyint(wx * float(kSubpixel))), int32_t(std::nearbyint(wy * float(kSubpixel))),
            std::clamp(clip.z * inv_w, 0.0f, 1.0f), inv_w};
  }

  void transform_vertices() {
    const std::vector<InstanceView> &visible = bins.visible;
    vertex_base.resize(visible.size() + 1, 0);
    for (size_t i = 0; i < visible.size(); ++i)
      vertex_base[i + 1] = vertex_base[i] + visible[i].prim->positions.size();
    work.clip.resize(vertex_base.back());
    work.codes.resize(vertex_base.back());
    work.window.resize(vertex_base.back());
    tbb::parallel_for(
        tbb::blocked_range<size_t>(0, vertex_base.back(), 4096), [&](const tbb::blocked_range<size_t> &r) {
          size_t inst =
              size_t(std::upper_bound(vertex_base.begin(), vertex_base.end(), r.begin()) - vertex_base.begin()) - 1;
          for (size_t v = r.begin(); v != r.end(); ++v) {
            while (v >= vertex_base[inst + 1])
              ++inst;
            const glm::vec4 c =
                visible[inst].object_to_clip * glm::vec4(visible[inst].prim->positions[v - vertex_base[inst]], 1.0f);
            work.clip[v] = c;
            work.codes[v] = outcode(c, guard);
            // Shared by the vertex's triangles; one that needs clipping gets new vertices instead.
            if (!(work.codes[v] & (kMustClipBits | kNonFinite))) work.window[v] = to_window(c);
          }
        });
  }

  // Splits the visible triangles into fixed chunks; chunk memory from earlier renders is reused.
  void make_chunks() {
    size_t count = 0;
    for (size_t i = 0; i < bins.visible.size(); ++i) {
      const uint32_t n = bins.visible[i].prim->triangle_count();
      for (uint32_t t = 0; t < n; t += kTrianglesPerChunk) {
        if (count == work.chunks.size()) work.chunks.emplace_back();
        Chunk &c = work.chunks[count++];
        c.instance = uint32_t(i);
        c.first_triangle = t;
        c.triangle_end = std::min(n, t + kTrianglesPerChunk);
        c.records.clear();
        c.clip_bary.clear();
        c.counters = {};
      }
    }
    bins.chunks = std::span<Chunk>(work.chunks.data(), count);
  }

  template <typename F> void for_each_tile(const TriangleRecord &r, F f) const {
    for (int ty = tile_row[size_t(r.py0)]; ty <= tile_row[size_t(r.py1)]; ++ty)
      for (int tx = tile_column[size_t(r.px0)]; tx <= tile_column[size_t(r.px1)]; ++tx)
        f(uint32_t(ty * bins.view.tiles_x + tx));
  }

  // Culls and bins one (possibly clipped) triangle.
  void emit(Chunk &chunk, const InstanceView &iv, uint32_t triangle, const std::array<WindowVertex, 3> &v,
            const glm::mat3 *clip_bary) const {
    TriangleRecord r{};
    for (int k = 0; k < 3; ++k) {
      r.x[k] = v[size_t(k)].x;
      r.y[k] = v[size_t(k)].y;
      r.z[k] = v[size_t(k)].z;
      r.inv_w[k] = v[size_t(k)].inv_w;
    }
    int64_t area = (int64_t(r.x[1]) - r.x[0]) * (int64_t(r.y[2]) - r.y[0]) -
                   (int64_t(r.y[1]) - r.y[0]) * (int64_t(r.x[2]) - r.x[0]);
    if (area == 0) {
      ++chunk.counters.triangles_degenerate;
      return;
    }
    // glTF front faces are counter-clockwise in NDC (y up), which is a negative area here (y down).
    const bool front = (area < 0) != iv.inst->flips_winding;
    if (!front && !iv.material->double_sided && cull_back_faces) {
      ++chunk.counters.triangles_backface;
      return;
    }
    r.flags = front ? 0 : kBackFace;
    if (area < 0) {
      std::swap(r.x[1], r.x[2]);
      std::swap(r.y[1], r.y[2]);
      std::swap(r.z[1], r.z[2]);
      std::swap(r.inv_w[1], r.inv_w[2]);
      r.flags |= kSwapped;
      area = -area;
    }
    r.area = area;
    const SampleSpan &span = bins.span;
    const int64_t min_x = std::min({r.x[0], r.x[1], r.x[2]}), max_x = std::max({r.x[0], r.x[1], r.x[2]});
    const int64_t min_y = std::min({r.y[0], r.y[1], r.y[2]}), max_y = std::max({r.y[0], r.y[1], r.y[2]});
    // Pixels with a sample of the span inside the bounding box: p * 256 + o in [min, max].
    const int64_t px0 = std::max<int64_t>(0, ceil_div(min_x - span.x1, kSubpixel));
    const int64_t px1 = std::min<int64_t>(bins.view.width - 1, floor_div(max_x - span.x0, kSubpixel));
    const int64_t py0 = std::max<int64_t>(0, ceil_div(min_y - span.y1, kSubpixel));
    const int64_t py1 = std::min<int64_t>(bins.view.height - 1, floor_div(max_y - span.y0, kSubpixel));
    if (px0 > px1 || py0 > py1) {
      ++chunk.counters.triangles_no_sample;
      return;
    }
    r.px0 = int16_t(px0), r.px1 = int16_t(px1), r.py0 = int16_t(py0), r.py1 = int16_t(py1);
    r.instance = chunk.instance;
    r.triangle = triangle;
    if (iv.material->alpha_mode == AlphaMode::Mask) r.flags |= kAlphaMask;
    if (clip_bary) {
      glm::mat3 m = *clip_bary;
      if (r.flags & kSwapped) std::swap(m[1], m[2]);
      r.flags |= kClipped;
      r.clip_bary = uint32_t(chunk.clip_bary.size());
      chunk.clip_bary.push_back(m);
    }
    chunk.records.push_back(r);
    ++chunk.counters.triangles_binned;
    for_each_tile(r, [&](uint32_t tile) { ++chunk.tile_offsets[tile + 1]; });
  }

  void setup_chunk(Chunk &chunk) const {
    const InstanceView &iv = bins.visible[chunk.instance];
    const size_t base = vertex_base[chunk.instance];
    const uint32_t *indices = iv.prim->indices.data();
    chunk.tile_offsets.assign(size_t(bins.view.tile_count()) + 1, 0);
    chunk.records.reserve(chunk.triangle_end - chunk.first_triangle); // clipping rarely adds more
    for (uint32_t t = chunk.first_triangle; t < chunk.triangle_end; ++t) {
      const uint32_t *tri = indices + 3 * size_t(t);
      const size_t v0 = base + tri[0], v1 = base + tri[1], v2 = base + tri[2];
      const uint16_t c0 = work.codes[v0], c1 = work.codes[v1], c2 = work.codes[v2];
      if ((c0 | c1 | c2) & kNonFinite) {
        ++chunk.counters.triangles_nonfinite;
        ++chunk.counters.triangles_outside;
        continue;
      }
      if (c0 & c1 & c2 & kViewportBits) {
        ++chunk.counters.triangles_outside;
        continue;
      }
      const uint16_t must_clip = (c0 | c1 | c2) & kMustClipBits;
      if (!must_clip) {
        emit(chunk, iv, t, {work.window[v0], work.window[v1], work.window[v2]}, nullptr);
        continue;
      }
      ++chunk.counters.triangles_clipped;
      const ClipPolygon poly = clip_triangle(work.clip[v0], work.clip[v1], work.clip[v2], must_clip, guard);
      if (poly.count == 0) {
        ++chunk.counters.triangles_outside;
        continue;
      }
      for (int k = 1; k + 1 < poly.count; ++k) {
        const ClipVertex &a = poly.v[0], &b = poly.v[size_t(k)], &c = poly.v[size_t(k + 1)];
        const glm::mat3 bary(a.bary, b.bary, c.bary);
        emit(chunk, iv, t, {to_window(a.clip), to_window(b.clip), to_window(c.clip)}, &bary);
      }
    }
    // Counting sort by tile (emit() counted): each tile's list keeps submission order.
    std::partial_sum(chunk.tile_offsets.begin(), chunk.tile_offsets.end(), chunk.tile_offsets.begin());
    // At least the records' room (a huge page: kTrianglesPerChunk); smaller, the copies would
    // take 4 KB page faults.
    chunk.binned.reserve(std::max<size_t>(chunk.tile_offsets.back(), chunk.records.capacity()));
    chunk.binned.resize(chunk.tile_offsets.back());
    std::vector<uint32_t> cursor(chunk.tile_offsets.begin(), chunk.tile_offsets.end() - 1);
    for (const TriangleRecord &r : chunk.records)
      for_each_tile(r, [&](uint32_t tile) { chunk.binned[cursor[tile]++] = r; });
    chunk.records.clear();
  }
};

} // namespace

Bins setup_triangles(const Scene &scene, const Camera &camera, const RasterParams &params, PassKind kind,
                     SampleSpan span, GeometryWorkspace::Buffers &work) {
  const auto start = std::chrono::steady_clock::now();
  if (params.width <= 0 || params.height <= 0 || params.width > int(kMaxPixelsPerSide) ||
      params.height > int(kMaxPixelsPerSide))
    throw Error("raster parameters", "width and height must be within 1..16384 pixels");
  if (params.raster_tile < 4 || params.raster_tile > 256)
    throw Error("raster parameters", "raster_tile must be within 4..256 pixels");
  if (span.x0 < 0 || span.x1 >= kSubpixel || span.y0 < 0 || span.y1 >= kSubpixel || span.x0 > span.x1 ||
      span.y0 > span.y1)
    throw Error("raster parameters", "sample positions must lie inside the pixel (0..255 in 1/256 pixel)");
  Bins bins;
  bins.view = {params.width, params.height, params.raster_tile,
               (params.width + params.raster_tile - 1) / params.raster_tile,
               (params.height + params.raster_tile - 1) / params.raster_tile};
  bins.span = span;
  Setup setup{scene,
              camera,
              kind,
              params.cull_back_faces,
              GuardBand::for_viewport(params.width, params.height),
              camera.world_to_clip(),
              work,
              bins,
              {},
              {},
              {}};
  for (int x = 0; x < params.width; ++x)
    setup.tile_column.push_back(uint16_t(x / params.raster_tile));
  for (int y = 0; y < params.height; ++y)
    setup.tile_row.push_back(uint16_t(y / params.raster_tile));
  setup.select_instances();
  setup.transform_vertices();
  setup.make_chunks();
  tbb::parallel_for(
      tbb::blocked_range<size_t>(0, bins.chunks.size(), 1),
      [&](const tbb::blocked_range<size_t> &r) {
        for (size_t c = r.begin(); c != r.end(); ++c)
          setup.setup_chunk(bins.chunks[c]);
      },
      tbb::simple_partitioner());
  for (const Chunk &c : bins.chunks)
    combine_counters(bins.counters, c.counters);
  bins.counters.setup_ns = elapsed_ns(start);
  return bins;
}

GeometryCounters pass_counters(const Bins &bins, const std::vector<GeometryCounters> &tiles) {
  GeometryCounters counters = bins.counters;
  for (const GeometryCounters &c : tiles)
    combine_counters(counters, c);
  counters.triangles_culled = counters.triangles_culled + counters.triangles_backface + counters.triangles_outside;
  return counters;
}

} // namespace dsr
