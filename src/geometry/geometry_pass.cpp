#include "dsr/geometry_pass.hpp"

#include <algorithm>
#include <atomic>
#include <bit>
#include <chrono>
#include <cmath>
#include <numeric>
#include <optional>
#include <span>
#include <stdexcept>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "dsr/error.hpp"
#include "dsr/limits.hpp"
#include "dsr/texture.hpp"
#include "geometry/clip.hpp"
#include "texture/surface_textures.hpp"

namespace dsr {

LayerSet gbuffer_layers_needed(const Scene &scene, LayerSet requested) {
  LayerSet layers = requested;
  bool any_uv = false, any_emission = false;
  for (const Instance &inst : scene.instances) {
    const Primitive &prim = scene.primitives[size_t(inst.primitive)];
    any_uv = any_uv || !prim.texcoords[0].empty();
    const Material &m = scene.material_of(prim);
    any_emission = any_emission || m.emits();
  }
  if (!any_uv) layers.erase(Layer::UV);
  if (!any_emission) layers.erase(Layer::Emission);
  return layers;
}

namespace {

constexpr int kSubpixelBits = 8;
constexpr int64_t kSubpixel = 1 << kSubpixelBits;
constexpr uint32_t kMaxTrianglesPerChunk = 1u << 20;
constexpr uint32_t kNoRecord = 0xFFFFFFFFu;

enum RecordFlags : uint8_t {
  kBackFace = 1 << 0,  // a back face of a double-sided material: normals are flipped
  kSwapped = 1 << 1,   // vertices 1 and 2 were swapped to make the window-space area positive
  kClipped = 1 << 2,   // barycentrics map through the record's clip_bary matrix
  kAlphaMask = 1 << 3, // alpha MASK: the sample is discarded below the cutoff
};

// A triangle after clipping, projection and snapping, ready to rasterize: vertex order gives
// a positive window-space area, so the interior is where all three edge functions are >= 0.
struct TriangleRecord {
  int32_t x[3], y[3]; // window coordinates in 1/256 pixel
  float z[3];         // window depth
  float inv_w[3];
  int64_t area; // twice the window-space area, in (1/256 pixel)^2
  uint32_t instance;
  uint32_t triangle;
  uint32_t clip_bary; // index into the chunk's clip_bary (3 columns) when kClipped
  uint8_t flags;
  int16_t px0, py0, px1, py1; // inclusive pixel bounds of the sample positions it may cover
};

struct Chunk {
  uint32_t instance = 0;
  uint32_t first_triangle = 0, triangle_end = 0;
  std::vector<TriangleRecord> records;
  std::vector<glm::mat3> clip_bary;   // columns: original barycentrics of each record vertex
  std::vector<uint32_t> tile_offsets; // CSR over tiles
  // Copies of the records in tile order (CSR by tile_offsets): a tile reads its triangles
  // sequentially instead of gathering them from all over `records`.
  std::vector<TriangleRecord> binned;
  GeometryCounters counters;
};

// Fragments of alpha-BLEND triangles: the tile-local pixel, window depth, and the triangle (an
// index into the tile's visited records).
struct Fragment {
  uint32_t local;
  float z;
  uint32_t ref;
};

using VisitedRecords = std::vector<std::pair<const TriangleRecord *, const Chunk *>>;

// One tile's transparent fragments: CSR by tile-local pixel, each pixel's list in compositing order.
struct TileFragments {
  VisitedRecords visited;
  std::vector<Fragment> fragments;
  std::vector<uint32_t> offsets;
  uint32_t max_count = 0; // the longest list
};

// A vertex in window space as a triangle record holds it: position snapped to 1/256 pixel, depth, 1/w.
struct WindowVertex {
  int32_t x, y;
  float z, inv_w;
};

static_assert(2 * sizeof(TriangleRecord) + 3 * (sizeof(glm::vec4) + sizeof(uint16_t) + sizeof(WindowVertex)) <=
                  kBytesPerInstancedTriangle,
              "the memory limits' estimate per triangle must hold what the geometry pass allocates");

} // namespace

struct GeometryWorkspace::Buffers {
  std::vector<glm::vec4> clip;               // clip-space position of every visible instance's vertices
  std::vector<uint16_t> codes;               // their outcodes
  std::vector<WindowVertex> window;          // their window positions, where no clipping is needed
  std::vector<Chunk> chunks;                 // triangle records and tile bins, in submission order; a render
                                             // uses a prefix, the rest keep their memory for later renders
  std::vector<TileFragments> fragment_tiles; // the forward pass's fragment lists
  std::vector<uint32_t> fragment_counts;     // and their lengths per pixel
};

GeometryWorkspace::GeometryWorkspace() : buffers_(std::make_unique<Buffers>()) {}
GeometryWorkspace::~GeometryWorkspace() = default;

namespace {

int64_t floor_div(int64_t a, int64_t b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }
int64_t ceil_div(int64_t a, int64_t b) { return -floor_div(-a, b); }

struct Edge {
  int64_t a, b, c; // E(px, py) = a * px + b * py + c, at sample positions in 1/256 pixel
  bool top_left;
};

// E_ij(p) = (x_j - x_i)(p_y - y_i) - (y_j - y_i)(p_x - x_i): >= 0 inside for positive area.
// Top-left rule (y down): left edges go up (dy < 0), top edges are horizontal going right.
Edge make_edge(int32_t xi, int32_t yi, int32_t xj, int32_t yj) {
  const int64_t dx = int64_t(xj) - xi, dy = int64_t(yj) - yi;
  return {-dy, dx, dy * xi - dx * yi, dy < 0 || (dy == 0 && dx > 0)};
}

// Where pixel `pixel` is sampled, in 1/256 pixel: `offset` from its top-left corner.
int64_t sample_coordinate(int pixel, int offset) { return int64_t(pixel) * kSubpixel + offset; }

struct Viewport {
  int width, height, tile, tiles_x, tiles_y;
  int tile_count() const { return tiles_x * tiles_y; }
};

// The per-triangle constants of interpolate(), computed once for a run of pixels.
struct InterpolationSetup {
  Edge e[3];
  double inv_area;
  glm::dvec3 q;        // 1 / w of the record's vertices
  glm::dvec3 ldx, ldy; // screen-space barycentric steps per pixel
  double sdx, sdy;
  glm::mat3 to_original; // record barycentrics -> original triangle's (clipping, swapped order)
  bool identity;
  int sample_x, sample_y; // the sample's offset in the pixel, 1/256 pixel
};

InterpolationSetup setup_interpolation(const TriangleRecord &r, const Chunk &chunk, int sample_x, int sample_y) {
  InterpolationSetup s;
  s.sample_x = sample_x;
  s.sample_y = sample_y;
  s.e[0] = make_edge(r.x[1], r.y[1], r.x[2], r.y[2]);
  s.e[1] = make_edge(r.x[2], r.y[2], r.x[0], r.y[0]);
  s.e[2] = make_edge(r.x[0], r.y[0], r.x[1], r.y[1]);
  s.inv_area = 1.0 / double(r.area);
  const double step = double(kSubpixel) * s.inv_area;
  s.ldx = glm::dvec3(double(s.e[0].a), double(s.e[1].a), double(s.e[2].a)) * step;
  s.ldy = glm::dvec3(double(s.e[0].b), double(s.e[1].b), double(s.e[2].b)) * step;
  s.q = glm::dvec3(r.inv_w[0], r.inv_w[1], r.inv_w[2]);
  s.sdx = glm::dot(s.ldx, s.q);
  s.sdy = glm::dot(s.ldy, s.q);
  s.identity = !(r.flags & (kClipped | kSwapped));
  if (r.flags & kClipped)
    s.to_original = chunk.clip_bary[r.clip_bary];
  else if (r.flags & kSwapped)
    s.to_original = glm::mat3(glm::vec3(1, 0, 0), glm::vec3(0, 0, 1), glm::vec3(0, 1, 0));
  else
    s.to_original = glm::mat3(1.0f);
  return s;
}

// Perspective-correct barycentrics of the original triangle at a pixel's sample; their screen
// derivatives only when `derivatives` (texture LOD needs them):
//   beta_i = l_i q_i / S, S = sum l_j q_j, d(beta_i) = (q_i dl_i - beta_i dS) / S.
Interpolant interpolate(const InterpolationSetup &s, int px, int py, bool derivatives) {
  const int64_t sx = sample_coordinate(px, s.sample_x), sy = sample_coordinate(py, s.sample_y);
  const glm::dvec3 l(double(s.e[0].a * sx + s.e[0].b * sy + s.e[0].c) * s.inv_area,
                     double(s.e[1].a * sx + s.e[1].b * sy + s.e[1].c) * s.inv_area,
                     double(s.e[2].a * sx + s.e[2].b * sy + s.e[2].c) * s.inv_area);
  const double inv_s = 1.0 / glm::dot(l, s.q);
  const glm::dvec3 beta = l * s.q * inv_s;
  Interpolant out{glm::vec3(beta), glm::vec3(0.0f), glm::vec3(0.0f)};
  if (derivatives) {
    out.ddx = glm::vec3((s.q * s.ldx - beta * s.sdx) * inv_s);
    out.ddy = glm::vec3((s.q * s.ldy - beta * s.sdy) * inv_s);
  }
  if (!s.identity) out = {s.to_original * out.b, s.to_original * out.ddx, s.to_original * out.ddy};
  return out;
}

struct InstanceView {
  const Instance *inst;
  const Primitive *prim;
  const Material *material;
  uint32_t material_id;
  glm::mat4 object_to_clip;
  bool textured; // the material samples a texture: interpolation needs screen derivatives
};

// Which instances a pass rasterizes: the G-buffer's (opaque and alpha MASK) or the forward pass's
// (alpha BLEND).
enum class PassKind { Opaque, Blend };

class GeometryPass {
public:
  // `span` (default: the settings' sample position alone) holds every sample position the pass
  // will rasterize at; triangles are binned with pixel bounds that hold them all.
  GeometryPass(const Scene &scene, const Camera &camera, const RenderSettings &settings, LayerSet layers,
               LayerSet sky_layers, GeometryWorkspace::Buffers &work, PassKind kind = PassKind::Opaque,
               std::optional<SampleSpan> span = std::nullopt)
      : kind_(kind), scene_(scene), camera_(camera), layers_(layers),
        sky_layers_((sky_layers | LayerSet{Layer::Z}) & layers), sample_x_(settings.sample_x),
        sample_y_(settings.sample_y),
        span_(span.value_or(SampleSpan{settings.sample_x, settings.sample_y, settings.sample_x, settings.sample_y})),
        view_{settings.width, settings.height, settings.raster_tile,
              (settings.width + settings.raster_tile - 1) / settings.raster_tile,
              (settings.height + settings.raster_tile - 1) / settings.raster_tile},
        guard_(GuardBand::for_viewport(settings.width, settings.height)), world_to_clip_(camera.world_to_clip()),
        camera_to_world_(glm::inverse(glm::dmat4(camera.world_to_camera))), format_(settings.gbuffer_format),
        anisotropy_(settings.anisotropy),
        triangles_per_chunk_(std::clamp<uint32_t>(settings.triangles_per_chunk, 1, kMaxTrianglesPerChunk)),
        clip_(work.clip), codes_(work.codes), window_(work.window), work_(work) {
    if (settings.width <= 0 || settings.height <= 0 || settings.width > 16384 || settings.height > 16384)
      throw Error("render settings", "image size must be within 1..16384 pixels per side");
    if (settings.raster_tile < 4 || settings.raster_tile > 256)
      throw Error("render settings", "raster tile size must be within 4..256 pixels");
    if (span_.x0 < 0 || span_.x1 >= kSubpixel || span_.y0 < 0 || span_.y1 >= kSubpixel || span_.x0 > span_.x1 ||
        span_.y0 > span_.y1)
      throw Error("render settings", "sample positions must lie inside the pixel (0..255 in 1/256 pixel)");
    set_sample(sample_x_, sample_y_);
    for (int x = 0; x < view_.width; ++x)
      tile_column_.push_back(uint16_t(x / view_.tile));
    for (int y = 0; y < view_.height; ++y)
      tile_row_.push_back(uint16_t(y / view_.tile));
    for (size_t l = 0; l < kLayerCount; ++l)
      if (sky_layers_.contains(Layer(l)) && !layer_info(Layer(l)).is_uint)
        for (int c = 0; c < layer_info(Layer(l)).channel_count; ++c)
          sky_channels_.emplace_back(Layer(l), c);
  }

  void run(GBuffer &gb, GeometryCounters &counters) {
    prepare();
    rasterize(gb, counters);
  }

  // Where the next rasterize() samples each pixel; inside the span given at construction.
  void set_sample(int x, int y) {
    if (x < span_.x0 || x > span_.x1 || y < span_.y0 || y > span_.y1)
      throw std::logic_error("GeometryPass: a sample position outside the span it was set up for");
    sample_x_ = x;
    sample_y_ = y;
  }

  // The G-buffer at the current sample position, from the triangles prepare() binned.
  void rasterize(GBuffer &gb, GeometryCounters &counters) {
    gb.allocate(view_.width, view_.height, layers_, camera_.reversed_z);
    gb.sky_cleared = sky_layers_ | (layers_ & LayerSet{Layer::Id, Layer::Coverage});
    clear_depth_blocks(gb);
    std::vector<GeometryCounters> tile_counters(size_t(view_.tile_count()));
    for_each_tile_parallel([&](int t) { render_tile(t, gb, tile_counters[size_t(t)]); });
    collect_counters(tile_counters, counters);
    counters_.setup_ns = 0; // the setup is timed once, with the first sample
  }

  // The forward pass's first half: every sample of a BLEND triangle in front of `opaque_depth`
  // (window depth, row-major), per tile in the compositing order of `mode`.
  void collect_fragments(const std::vector<float> &opaque_depth, const TransparencySettings &settings,
                         std::vector<TileFragments> &tiles, GeometryCounters &counters) {
    prepare();
    tiles.resize(size_t(view_.tile_count()));
    std::vector<GeometryCounters> tile_counters(size_t(view_.tile_count()));
    FragmentBudget budget{settings.max_fragment_bytes / sizeof(Fragment), settings.max_fragment_bytes};
    for_each_tile_parallel([&](int t) {
      collect_tile_fragments(t, opaque_depth, settings, budget, tiles[size_t(t)], tile_counters[size_t(t)]);
    });
    collect_counters(tile_counters, counters);
  }

  // The G-buffer of the k-th fragment of each pixel's list; pixels with fewer are sky. `alpha`
  // gets the fragments' base-colour alpha.
  void resolve_fragment_layer(const std::vector<TileFragments> &tiles, uint32_t k, GBuffer &gb,
                              std::vector<float> &alpha, GeometryCounters &counters) const {
    gb.allocate(view_.width, view_.height, layers_, camera_.reversed_z);
    gb.sky_cleared = sky_layers_ | LayerSet{Layer::Id};
    clear_depth_blocks(gb);
    alpha.resize(gb.pixel_count());
    std::vector<GeometryCounters> tile_counters(size_t(view_.tile_count()));
    for_each_tile_parallel([&](int t) {
      const TileFragments &tile = tiles[size_t(t)];
      // Without a fragment at layer k - 1 either, the tile was cleared then and is still clear.
      if (k > 0 && tile.max_count < k) return;
      const TileRect rect = tile_rect(t);
      std::vector<float> depth(rect.count(), clear_depth());
      std::vector<uint32_t> winner(rect.count(), kNoRecord);
      for (size_t p = 0; p < rect.count(); ++p)
        if (tile.offsets[p + 1] - tile.offsets[p] > k) {
          const Fragment &f = tile.fragments[tile.offsets[p] + k];
          depth[p] = f.z;
          winner[p] = f.ref;
        }
      resolve_tile(rect, depth.data(), winner.data(), tile.visited, gb, alpha.data(), tile_counters[size_t(t)]);
    });
    collect_counters(tile_counters, counters);
  }

  // Blocks of 8 pixels, or 4 for raster tiles of 4 (mod 8): each block lies in one tile, so only
  // its tile's thread writes it. Tiles of other sizes record no bounds.
  void clear_depth_blocks(GBuffer &gb) const {
    const int block = std::gcd(view_.tile, 8);
    if (!layers_.contains(Layer::Z) || block < 4) return;
    gb.depth_block = block;
    const size_t blocks = size_t((view_.width + block - 1) / block) * size_t((view_.height + block - 1) / block);
    gb.depth_block_min.assign(blocks, std::numeric_limits<float>::infinity());
    gb.depth_block_max.assign(blocks, -std::numeric_limits<float>::infinity());
  }

  // Selects, transforms, clips, snaps and bins the pass's triangles (once per pass).
  void prepare() {
    const auto start = std::chrono::steady_clock::now();
    select_instances();
    transform_vertices();
    make_chunks();
    tbb::parallel_for(
        tbb::blocked_range<size_t>(0, chunks_.size(), 1),
        [&](const tbb::blocked_range<size_t> &r) {
          for (size_t c = r.begin(); c != r.end(); ++c)
            setup_chunk(chunks_[c]);
        },
        tbb::simple_partitioner());
    counters_.setup_ns = elapsed_ns(start);
  }

  int tiles_x() const { return view_.tiles_x; }
  int tile_size() const { return view_.tile; }

private:
  template <typename F> static void for_each_tile_parallel_impl(int count, F f) {
    tbb::parallel_for(
        tbb::blocked_range<int>(0, count, 1),
        [&](const tbb::blocked_range<int> &r) {
          for (int t = r.begin(); t != r.end(); ++t)
            f(t);
        },
        tbb::simple_partitioner());
  }
  template <typename F> void for_each_tile_parallel(F f) const { for_each_tile_parallel_impl(view_.tile_count(), f); }

  void collect_counters(const std::vector<GeometryCounters> &tile_counters, GeometryCounters &counters) const {
    counters = counters_;
    for (const Chunk &c : chunks_)
      accumulate(counters, c.counters);
    for (const GeometryCounters &c : tile_counters)
      accumulate(counters, c);
    counters.triangles_culled = counters.triangles_culled + counters.triangles_backface + counters.triangles_outside;
  }

  float clear_depth() const { return camera_.reversed_z ? 0.0f : 1.0f; }

  static void accumulate(GeometryCounters &a, const GeometryCounters &b) {
    a.triangles_backface += b.triangles_backface;
    a.triangles_outside += b.triangles_outside;
    a.triangles_clipped += b.triangles_clipped;
    a.triangles_degenerate += b.triangles_degenerate;
    a.triangles_no_sample += b.triangles_no_sample;
    a.triangles_nonfinite += b.triangles_nonfinite;
    a.triangles_binned += b.triangles_binned;
    a.pixels_covered += b.pixels_covered;
    a.samples_alpha_discarded += b.samples_alpha_discarded;
    a.nonfinite_replaced += b.nonfinite_replaced;
    a.normals_replaced += b.normals_replaced;
    a.transparent_fragments += b.transparent_fragments;
    a.transparent_fragments_dropped += b.transparent_fragments_dropped;
    a.raster_ns += b.raster_ns;
    a.resolve_ns += b.resolve_ns;
  }

  static uint64_t elapsed_ns(std::chrono::steady_clock::time_point since) {
    return uint64_t(
        std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - since).count());
  }

  // Frustum culling by world bounds, and alpha BLEND left to the forward pass.
  void select_instances() {
    counters_.instances_total = scene_.instances.size();
    for (size_t i = 0; i < scene_.instances.size(); ++i) {
      const Instance &inst = scene_.instances[i];
      const Primitive &prim = scene_.primitives[size_t(inst.primitive)];
      const Material &m = scene_.material_of(prim);
      const bool blend = m.alpha_mode == AlphaMode::Blend;
      if (blend != (kind_ == PassKind::Blend)) {
        if (blend) ++counters_.blend_primitives_deferred;
        continue;
      }
      counters_.triangles_submitted += prim.triangle_count();
      if (outside_frustum(inst.world_bounds)) {
        ++counters_.instances_culled;
        counters_.triangles_culled += prim.triangle_count();
        continue;
      }
      visible_.push_back({&inst, &prim, &m, prim.material >= 0 ? uint32_t(prim.material) : kDefaultMaterialId,
                          world_to_clip_ * inst.world, m.textured()});
      visible_index_.push_back(uint32_t(i));
    }
    // Back to front by the view depth of the bounds' centre (camera looks down -Z), ties in
    // submission order: the draw order of a renderer that sorts its transparent objects.
    if (kind_ != PassKind::Blend) return;
    std::vector<uint32_t> order(visible_.size());
    std::iota(order.begin(), order.end(), 0u);
    auto view_z = [&](uint32_t v) {
      const Bounds &b = visible_[v].inst->world_bounds;
      return (camera_.world_to_camera * glm::vec4(0.5f * (b.min + b.max), 1.0f)).z;
    };
    std::stable_sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) { return view_z(a) < view_z(b); });
    object_rank_.resize(visible_.size());
    for (uint32_t r = 0; r < order.size(); ++r)
      object_rank_[order[r]] = r;
  }

  bool outside_frustum(const Bounds &b) const {
    if (b.empty()) return true;
    uint16_t all = 0xFFFF;
    for (int i = 0; i < 8; ++i) {
      const glm::vec3 corner((i & 1) ? b.max.x : b.min.x, (i & 2) ? b.max.y : b.min.y, (i & 4) ? b.max.z : b.min.z);
      all &= outcode(world_to_clip_ * glm::vec4(corner, 1.0f), guard_);
    }
    return (all & kViewportBits) != 0 && !(all & kNonFinite);
  }

  void transform_vertices() {
    vertex_base_.resize(visible_.size() + 1, 0);
    for (size_t i = 0; i < visible_.size(); ++i)
      vertex_base_[i + 1] = vertex_base_[i] + visible_[i].prim->positions.size();
    clip_.resize(vertex_base_.back());
    codes_.resize(vertex_base_.back());
    window_.resize(vertex_base_.back());
    tbb::parallel_for(
        tbb::blocked_range<size_t>(0, vertex_base_.back(), 4096), [&](const tbb::blocked_range<size_t> &r) {
          size_t inst =
              size_t(std::upper_bound(vertex_base_.begin(), vertex_base_.end(), r.begin()) - vertex_base_.begin()) - 1;
          for (size_t v = r.begin(); v != r.end(); ++v) {
            while (v >= vertex_base_[inst + 1])
              ++inst;
            const glm::vec4 c =
                visible_[inst].object_to_clip * glm::vec4(visible_[inst].prim->positions[v - vertex_base_[inst]], 1.0f);
            clip_[v] = c;
            codes_[v] = outcode(c, guard_);
            // Shared by the vertex's triangles; one that needs clipping gets new vertices instead.
            if (!(codes_[v] & (kMustClipBits | kNonFinite))) window_[v] = to_window(c);
          }
        });
  }

  // Splits the visible triangles into fixed chunks; chunk memory from earlier renders is reused.
  void make_chunks() {
    size_t count = 0;
    for (size_t i = 0; i < visible_.size(); ++i) {
      const uint32_t n = visible_[i].prim->triangle_count();
      for (uint32_t t = 0; t < n; t += triangles_per_chunk_) {
        if (count == work_.chunks.size()) work_.chunks.emplace_back();
        Chunk &c = work_.chunks[count++];
        c.instance = uint32_t(i);
        c.first_triangle = t;
        c.triangle_end = std::min(n, t + triangles_per_chunk_);
        c.records.clear();
        c.clip_bary.clear();
        c.counters = {};
      }
    }
    chunks_ = std::span<Chunk>(work_.chunks.data(), count);
  }

  void setup_chunk(Chunk &chunk) {
    const InstanceView &iv = visible_[chunk.instance];
    const size_t base = vertex_base_[chunk.instance];
    const uint32_t *indices = iv.prim->indices.data();
    chunk.tile_offsets.assign(size_t(view_.tile_count()) + 1, 0);
    chunk.records.reserve(chunk.triangle_end - chunk.first_triangle); // clipping rarely adds more
    for (uint32_t t = chunk.first_triangle; t < chunk.triangle_end; ++t) {
      const uint32_t *tri = indices + 3 * size_t(t);
      const size_t v0 = base + tri[0], v1 = base + tri[1], v2 = base + tri[2];
      const uint16_t c0 = codes_[v0], c1 = codes_[v1], c2 = codes_[v2];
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
        emit(chunk, iv, t, {window_[v0], window_[v1], window_[v2]}, nullptr);
        continue;
      }
      ++chunk.counters.triangles_clipped;
      const ClipPolygon poly = clip_triangle(clip_[v0], clip_[v1], clip_[v2], must_clip, guard_);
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
    chunk.binned.resize(chunk.tile_offsets.back());
    std::vector<uint32_t> cursor(chunk.tile_offsets.begin(), chunk.tile_offsets.end() - 1);
    for (const TriangleRecord &r : chunk.records)
      for_each_tile(r, [&](uint32_t tile) { chunk.binned[cursor[tile]++] = r; });
    chunk.records.clear();
  }

  template <typename F> void for_each_tile(const TriangleRecord &r, F f) const {
    for (int ty = tile_row_[size_t(r.py0)]; ty <= tile_row_[size_t(r.py1)]; ++ty)
      for (int tx = tile_column_[size_t(r.px0)]; tx <= tile_column_[size_t(r.px1)]; ++tx)
        f(uint32_t(ty * view_.tiles_x + tx));
  }

  // Projects a clip-space vertex inside the guard band and the depth range to the window, and
  // snaps it to 1/256 pixel.
  WindowVertex to_window(const glm::vec4 &clip) const {
    const float half_w = 0.5f * float(view_.width), half_h = 0.5f * float(view_.height);
    const float inv_w = 1.0f / clip.w;
    const float wx = (clip.x * inv_w) * half_w + half_w;
    const float wy = half_h - (clip.y * inv_w) * half_h;
    return {int32_t(std::nearbyint(wx * float(kSubpixel))), int32_t(std::nearbyint(wy * float(kSubpixel))),
            std::clamp(clip.z * inv_w, 0.0f, 1.0f), inv_w};
  }

  // Culls and bins one (possibly clipped) triangle.
  void emit(Chunk &chunk, const InstanceView &iv, uint32_t triangle, const std::array<WindowVertex, 3> &v,
            const glm::mat3 *clip_bary) {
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
    if (!front && !iv.material->double_sided) {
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
    const int64_t min_x = std::min({r.x[0], r.x[1], r.x[2]}), max_x = std::max({r.x[0], r.x[1], r.x[2]});
    const int64_t min_y = std::min({r.y[0], r.y[1], r.y[2]}), max_y = std::max({r.y[0], r.y[1], r.y[2]});
    // Pixels with a sample of the span inside the bounding box: p * 256 + o in [min, max].
    const int64_t px0 = std::max<int64_t>(0, ceil_div(min_x - span_.x1, kSubpixel));
    const int64_t px1 = std::min<int64_t>(view_.width - 1, floor_div(max_x - span_.x0, kSubpixel));
    const int64_t py0 = std::max<int64_t>(0, ceil_div(min_y - span_.y1, kSubpixel));
    const int64_t py1 = std::min<int64_t>(view_.height - 1, floor_div(max_y - span_.y0, kSubpixel));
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

  bool alpha_passes(const TriangleRecord &r, const Chunk &chunk, int px, int py) const {
    const InstanceView &iv = visible_[r.instance];
    const Interpolant ip = interpolate(setup_interpolation(r, chunk, sample_x_, sample_y_), px, py, true);
    const TextureContext tc{scene_, *iv.prim, iv.prim->indices.data() + 3 * size_t(r.triangle), ip, anisotropy_};
    return tc.base_color(*iv.material).a >= iv.material->alpha_cutoff;
  }

  struct TileRect {
    int x0, y0, x1, y1; // inclusive pixel bounds
    int width() const { return x1 - x0 + 1; }
    size_t count() const { return size_t(width()) * size_t(y1 - y0 + 1); }
  };

  TileRect tile_rect(int tile) const {
    const int x0 = (tile % view_.tiles_x) * view_.tile, y0 = (tile / view_.tiles_x) * view_.tile;
    return {x0, y0, std::min(x0 + view_.tile, view_.width) - 1, std::min(y0 + view_.tile, view_.height) - 1};
  }

  // Calls covered(local, px, py, z, record, chunk, ref) for each sample of the tile inside a
  // triangle, triangles in submission order; `visited[ref]` is the triangle.
  template <typename Covered>
  void rasterize_tile(int tile, const TileRect &rect, VisitedRecords &visited, Covered &&covered) const {
    const int tw = rect.width();
    for (size_t c = 0; c < chunks_.size(); ++c) {
      const Chunk &chunk = chunks_[c];
      for (uint32_t k = chunk.tile_offsets[size_t(tile)]; k < chunk.tile_offsets[size_t(tile) + 1]; ++k) {
        const TriangleRecord &r = chunk.binned[k];
        const int bx0 = std::max<int>(r.px0, rect.x0), bx1 = std::min<int>(r.px1, rect.x1);
        const int by0 = std::max<int>(r.py0, rect.y0), by1 = std::min<int>(r.py1, rect.y1);
        const Edge e[3] = {make_edge(r.x[1], r.y[1], r.x[2], r.y[2]), make_edge(r.x[2], r.y[2], r.x[0], r.y[0]),
                           make_edge(r.x[0], r.y[0], r.x[1], r.y[1])};
        // Top-left rule: a sample on a non-top-left edge is outside (E >= 1 instead of E >= 0).
        const int64_t bias[3] = {e[0].top_left ? 0 : 1, e[1].top_left ? 0 : 1, e[2].top_left ? 0 : 1};
        const int64_t sx = sample_coordinate(bx0, sample_x_), sy = sample_coordinate(by0, sample_y_);
        int64_t row[3];
        for (int i = 0; i < 3; ++i)
          row[i] = e[i].a * sx + e[i].b * sy + e[i].c - bias[i];
        const float inv_area = 1.0f / float(r.area);
        const float dz1 = r.z[1] - r.z[0], dz2 = r.z[2] - r.z[0];
        const auto ref = uint32_t(visited.size());
        visited.emplace_back(&r, &chunk);
        for (int py = by0; py <= by1; ++py) {
          int64_t w0 = row[0], w1 = row[1], w2 = row[2];
          for (int px = bx0; px <= bx1; ++px) {
            if ((w0 | w1 | w2) >= 0) {
              const size_t local = size_t(py - rect.y0) * size_t(tw) + size_t(px - rect.x0);
              const float l1 = float(w1 + bias[1]) * inv_area, l2 = float(w2 + bias[2]) * inv_area;
              covered(local, px, py, r.z[0] + l1 * dz1 + l2 * dz2, r, chunk, ref);
            }
            w0 += e[0].a * kSubpixel;
            w1 += e[1].a * kSubpixel;
            w2 += e[2].a * kSubpixel;
          }
          for (int i = 0; i < 3; ++i)
            row[i] += e[i].b * kSubpixel;
        }
      }
    }
  }

  void render_tile(int tile, GBuffer &gb, GeometryCounters &counters) const {
    const auto start = std::chrono::steady_clock::now();
    const TileRect rect = tile_rect(tile);
    const bool reversed = camera_.reversed_z;
    std::vector<float> depth(rect.count(), clear_depth());
    std::vector<uint32_t> winner(rect.count(), kNoRecord); // index into `visited`
    VisitedRecords visited;
    uint32_t *coverage = layers_.contains(Layer::Coverage) ? gb.coverage.data() : nullptr;
    if (coverage)
      for (int py = rect.y0; py <= rect.y1; ++py)
        std::fill_n(coverage + size_t(py) * size_t(view_.width) + size_t(rect.x0), rect.width(), 0u);
    rasterize_tile(
        tile, rect, visited,
        [&](size_t local, int px, int py, float z, const TriangleRecord &r, const Chunk &chunk, uint32_t ref) {
          if (coverage) ++coverage[size_t(py) * size_t(view_.width) + size_t(px)];
          if (!(reversed ? z > depth[local] : z < depth[local])) return;
          if ((r.flags & kAlphaMask) && !alpha_passes(r, chunk, px, py)) {
            ++counters.samples_alpha_discarded;
            return;
          }
          depth[local] = z;
          winner[local] = ref;
        });
    counters.raster_ns += elapsed_ns(start);
    resolve_tile(rect, depth.data(), winner.data(), visited, gb, nullptr, counters);
  }

  // The fragments of all tiles, counted while they are made (a block at a time), so that no tile
  // allocates much past the limit before it is checked.
  struct FragmentBudget {
    uint64_t limit;
    uint64_t bytes;
    std::atomic<uint64_t> used{0};
    static constexpr uint64_t kBlock = 1 << 16;

    void take(uint64_t count) {
      if (used.fetch_add(count) + count > limit)
        throw Error("transparency", "the transparent fragments of this render need more than the " +
                                        std::to_string(bytes >> 20) +
                                        " MiB allowed (--fragment-memory); raise it, or lower the image size");
    }
  };

  void collect_tile_fragments(int tile, const std::vector<float> &opaque_depth, const TransparencySettings &settings,
                              FragmentBudget &budget, TileFragments &out, GeometryCounters &counters) const {
    const auto start = std::chrono::steady_clock::now();
    const TileRect rect = tile_rect(tile);
    const bool reversed = camera_.reversed_z;
    out.visited.clear();
    out.fragments.clear();
    rasterize_tile(tile, rect, out.visited,
                   [&](size_t local, int px, int py, float z, const TriangleRecord &, const Chunk &, uint32_t ref) {
                     const float opaque = opaque_depth[size_t(py) * size_t(view_.width) + size_t(px)];
                     if (!(reversed ? z > opaque : z < opaque)) return;
                     out.fragments.push_back({uint32_t(local), z, ref});
                     if (out.fragments.size() % FragmentBudget::kBlock == 0) budget.take(FragmentBudget::kBlock);
                   });
    budget.take(out.fragments.size() % FragmentBudget::kBlock);
    // Compositing order, first composited first: the farthest fragment (or the object drawn
    // first); the stable sort keeps submission order among equals.
    auto farther = [reversed](float a, float b) { return reversed ? a < b : a > b; };
    if (settings.mode == TransparencyMode::SortedByObject)
      std::stable_sort(out.fragments.begin(), out.fragments.end(), [&](const Fragment &a, const Fragment &b) {
        if (a.local != b.local) return a.local < b.local;
        return object_rank_[out.visited[a.ref].first->instance] < object_rank_[out.visited[b.ref].first->instance];
      });
    else
      std::stable_sort(out.fragments.begin(), out.fragments.end(), [&](const Fragment &a, const Fragment &b) {
        return a.local != b.local ? a.local < b.local : farther(a.z, b.z);
      });
    out.offsets.assign(rect.count() + 1, 0);
    for (const Fragment &f : out.fragments)
      ++out.offsets[f.local + 1];
    if (settings.mode == TransparencyMode::KLayers) { // keep the k nearest: the end of each list
      const auto k = uint32_t(std::max(settings.k_layers, 0));
      size_t kept = 0, read = 0;
      for (size_t p = 0; p < rect.count(); ++p) {
        const uint32_t n = out.offsets[p + 1];
        const uint32_t skip = n > k ? n - k : 0;
        counters.transparent_fragments_dropped += skip;
        for (uint32_t i = skip; i < n; ++i)
          out.fragments[kept++] = out.fragments[read + i];
        read += n;
        out.offsets[p + 1] = n - skip;
      }
      out.fragments.resize(kept);
    }
    out.max_count = *std::max_element(out.offsets.begin(), out.offsets.end());
    std::partial_sum(out.offsets.begin(), out.offsets.end(), out.offsets.begin());
    counters.transparent_fragments += out.fragments.size();
    counters.raster_ns += elapsed_ns(start);
  }

  // Writes the G-buffer pixels of one tile from the surface each pixel sees (winner, an index
  // into `visited`, or kNoRecord for sky) at window depth `depth`; `alpha` (optional) gets the
  // base-colour alpha. Each pixel is written once: runs of sky pixels get the clear values.
  void resolve_tile(const TileRect &rect, const float *depth, const uint32_t *winner, const VisitedRecords &visited,
                    GBuffer &gb, float *alpha, GeometryCounters &counters) const {
    const auto start = std::chrono::steady_clock::now();
    const int tw = rect.width();
    SurfaceSetup surface;
    for (int py = rect.y0; py <= rect.y1; ++py) {
      const size_t row = size_t(py) * size_t(view_.width);
      const uint32_t *refs = winner + size_t(py - rect.y0) * size_t(tw);
      std::copy_n(depth + size_t(py - rect.y0) * size_t(tw), tw, gb.depth.data() + row + size_t(rect.x0));
      for (int px = rect.x0; px <= rect.x1;) {
        if (refs[px - rect.x0] == kNoRecord) {
          int end = px;
          while (end <= rect.x1 && refs[end - rect.x0] == kNoRecord)
            ++end;
          clear_run(gb, row + size_t(px), size_t(end - px));
          px = end;
          continue;
        }
        ++counters.pixels_covered;
        if (refs[px - rect.x0] != surface.ref) {
          surface.ref = refs[px - rect.x0];
          setup_surface(*visited[surface.ref].first, *visited[surface.ref].second, surface);
        }
        resolve(surface, px, py, row + size_t(px), gb, alpha, counters);
        ++px;
      }
    }
    counters.resolve_ns += elapsed_ns(start);
  }

  // What resolve() needs of the triangle a pixel sees; neighbouring pixels mostly see the same one.
  struct SurfaceSetup {
    uint32_t ref = kNoRecord; // which visited record this was set up for
    const TriangleRecord *record = nullptr;
    const InstanceView *view = nullptr;
    const uint32_t *tri = nullptr;
    InterpolationSetup interpolation;
    glm::vec3 ng{0.0f}; // geometric_normal(), when the Ng layer or N of a mesh without normals needs it
    bool textured = false;
  };

  void clear_run(GBuffer &gb, size_t first, size_t count) const {
    for (const auto &[layer, channel] : sky_channels_)
      std::fill_n(gb.plane(layer, channel) + first, count, clear_value(layer));
    for (auto &plane : gb.id)
      std::fill_n(plane.data() + first, count, kNoHit);
  }

  void setup_surface(const TriangleRecord &record, const Chunk &chunk, SurfaceSetup &s) const {
    s.record = &record;
    s.view = &visible_[s.record->instance];
    const Primitive &prim = *s.view->prim;
    s.tri = prim.indices.data() + 3 * size_t(s.record->triangle);
    s.interpolation = setup_interpolation(*s.record, chunk, sample_x_, sample_y_);
    s.textured = s.view->textured;
    // Without vertex normals N is Ng; otherwise N needs it only to replace a zero normal (rare).
    if (layers_.contains(Layer::Ng) || (layers_.contains(Layer::N) && prim.normals.empty())) s.ng = geometric_normal(s);
  }

  // The triangle's unit normal in world space, facing the viewer on back faces.
  glm::vec3 geometric_normal(const SurfaceSetup &s) const {
    const glm::vec3 ng = safe_normalize(face_normal(*s.view->prim, *s.view->inst, s.tri));
    return (s.record->flags & kBackFace) ? -ng : ng;
  }

  // The world position a careful GPU shader rebuilds from a D32 depth buffer, in float: the view
  // depth from the window depth through the projection's z row (perspective: z_v = -P32 / (z +
  // P22); orthographic: (z - P32) / P22), then the view ray through the pixel's sample position
  // scaled to it, then camera to world. (A 4x4 inverse view-projection applied in float instead,
  // its w cancelling, was 7 times further off at the worst pixel of DamagedHelmet at 160x120.)
  glm::vec3 position_from_depth(int px, int py, float depth) const {
    const glm::mat4 &m = camera_.projection;
    const float x = 2.0f * (float(px) + float(sample_x_) / float(kSubpixel)) / float(view_.width) - 1.0f;
    const float y = 1.0f - 2.0f * (float(py) + float(sample_y_) / float(kSubpixel)) / float(view_.height);
    const bool perspective = camera_.type == ProjectionType::Perspective;
    const float z_view = perspective ? -m[3][2] / (depth + m[2][2]) : (depth - m[3][2]) / m[2][2];
    const float w = perspective ? -z_view : 1.0f;
    const glm::vec4 view((x * w - m[2][0] * z_view - m[3][0]) / m[0][0], (y * w - m[2][1] * z_view - m[3][1]) / m[1][1],
                         z_view, 1.0f);
    return glm::vec3(camera_to_world_ * view);
  }

  // Writes the material and geometry values of the visible surface at one pixel; a layer the
  // surface has no data for (uv without TEXCOORD_0) gets the clear value.
  void resolve(const SurfaceSetup &surface, int px, int py, size_t pixel, GBuffer &gb, float *alpha,
               GeometryCounters &counters) const {
    const TriangleRecord &r = *surface.record;
    const InstanceView &iv = *surface.view;
    const Primitive &prim = *iv.prim;
    const Material &m = *iv.material;
    const uint32_t *tri = surface.tri;
    const Interpolant ip = interpolate(surface.interpolation, px, py, surface.textured);
    const TextureContext tc{scene_, prim, tri, ip, anisotropy_};
    const glm::mat4 &world = iv.inst->world;

    gb.id[0][pixel] = r.triangle;
    gb.id[1][pixel] = visible_index_[r.instance];
    gb.id[2][pixel] = iv.material_id;

    if (layers_.contains(Layer::P) || layers_.contains(Layer::Z)) {
      const glm::vec3 p_world = glm::vec3(world * glm::vec4(blend(prim.positions, tri, ip.b), 1.0f));
      if (layers_.contains(Layer::P))
        write3(gb, Layer::P, pixel,
               format_.position == PositionSource::FromDepth ? position_from_depth(px, py, gb.depth[pixel]) : p_world,
               counters);
      if (layers_.contains(Layer::Z)) {
        const float z_view = (camera_.world_to_camera * glm::vec4(p_world, 1.0f)).z;
        const float z = finite_or_zero(-z_view, counters);
        gb.plane(Layer::Z, 0)[pixel] = z;
        if (gb.depth_block > 0) { // blocks of 4 or 8: shifts, not divisions, for every pixel
          const int shift = std::countr_zero(unsigned(gb.depth_block));
          const size_t blocks_x = size_t((view_.width + gb.depth_block - 1) >> shift);
          const size_t b = size_t(py >> shift) * blocks_x + size_t(px >> shift);
          gb.depth_block_min[b] = std::min(gb.depth_block_min[b], z);
          gb.depth_block_max[b] = std::max(gb.depth_block_max[b], z);
        }
      }
    }
    if (layers_.contains(Layer::N)) {
      const bool flip = r.flags & kBackFace;
      glm::vec3 n = surface.ng;
      if (!prim.normals.empty()) {
        n = safe_normalize(iv.inst->normal_matrix * blend(prim.normals, tri, ip.b));
        if (flip) n = -n;
      }
      if (m.normal.present() && !prim.tangents.empty()) n = tc.normal_mapped(m, world, n);
      if (n == glm::vec3(0.0f)) { // safe_normalize's answer to no direction
        const glm::vec3 ng = prim.normals.empty() ? surface.ng : geometric_normal(surface);
        if (ng != glm::vec3(0.0f)) {
          n = ng;
          ++counters.normals_replaced;
        }
      }
      if (format_.normals == NormalEncoding::Octahedral16) n = oct_decode_snorm16(oct_encode_snorm16(n));
      write3(gb, Layer::N, pixel, n, counters);
    }
    if (layers_.contains(Layer::Ng)) write3(gb, Layer::Ng, pixel, surface.ng, counters);
    if (layers_.contains(Layer::Albedo) || alpha) {
      const glm::vec4 base = tc.base_color(m);
      if (layers_.contains(Layer::Albedo)) write3(gb, Layer::Albedo, pixel, glm::vec3(base), counters);
      if (alpha) alpha[pixel] = finite_or_zero(base.a, counters);
    }
    if (layers_.contains(Layer::Roughness) || layers_.contains(Layer::Metallic)) {
      const glm::vec2 rm = tc.roughness_metallic(m);
      if (layers_.contains(Layer::Roughness)) gb.plane(Layer::Roughness, 0)[pixel] = finite_or_zero(rm.x, counters);
      if (layers_.contains(Layer::Metallic)) gb.plane(Layer::Metallic, 0)[pixel] = finite_or_zero(rm.y, counters);
    }
    if (layers_.contains(Layer::Occlusion))
      gb.plane(Layer::Occlusion, 0)[pixel] = finite_or_zero(tc.occlusion(m), counters);
    if (layers_.contains(Layer::Emission)) write3(gb, Layer::Emission, pixel, tc.emission(m), counters);
    if (layers_.contains(Layer::UV)) {
      const glm::vec2 uv = prim.texcoords[0].empty() ? glm::vec2(0.0f) : blend(prim.texcoords[0], tri, ip.b);
      gb.plane(Layer::UV, 0)[pixel] = finite_or_zero(uv.x, counters);
      gb.plane(Layer::UV, 1)[pixel] = finite_or_zero(uv.y, counters);
    }
  }

  static float finite_or_zero(float v, GeometryCounters &counters) {
    if (std::isfinite(v)) return v;
    ++counters.nonfinite_replaced;
    return 0.0f;
  }

  static void write3(GBuffer &gb, Layer layer, size_t pixel, const glm::vec3 &v, GeometryCounters &counters) {
    for (int c = 0; c < 3; ++c)
      gb.plane(layer, c)[pixel] = finite_or_zero(v[c], counters);
  }

  PassKind kind_;
  const Scene &scene_;
  const Camera &camera_;
  LayerSet layers_;
  LayerSet sky_layers_;     // the layers whose sky pixels get the clear value
  int sample_x_, sample_y_; // the sample's offset in each pixel, 1/256 pixel
  SampleSpan span_;         // every offset the binned triangles serve
  Viewport view_;
  // Pixel column / row -> tile column / row: binning divides by the tile size twice per triangle
  // otherwise (MetalRoughSpheres: 4 ms of a 41 ms setup).
  std::vector<uint16_t> tile_column_, tile_row_;
  GuardBand guard_;
  glm::mat4 world_to_clip_;
  glm::mat4 camera_to_world_; // inverted in double
  GBufferFormat format_;
  int anisotropy_; // texture filtering: max anisotropy (1: isotropic)
  uint32_t triangles_per_chunk_;
  GeometryCounters counters_;
  std::vector<InstanceView> visible_;
  std::vector<uint32_t> visible_index_; // position of each visible instance in scene.instances
  std::vector<uint32_t> object_rank_;   // BLEND pass: each visible instance's place back to front
  std::vector<size_t> vertex_base_;
  std::vector<glm::vec4> &clip_;
  std::vector<uint16_t> &codes_;
  std::vector<WindowVertex> &window_;
  GeometryWorkspace::Buffers &work_;
  std::span<Chunk> chunks_;                         // the workspace's chunks in use
  std::vector<std::pair<Layer, int>> sky_channels_; // float planes of sky_layers_
};

} // namespace

struct TransparentFragments::Impl {
  std::optional<GeometryWorkspace> local; // when the caller gives no workspace
  std::optional<GeometryPass> pass;
  std::vector<TileFragments> *tiles = nullptr;
  std::vector<uint32_t> *counts = nullptr;
  uint32_t max_count = 0;
};

TransparentFragments::TransparentFragments(const Scene &scene, const Camera &camera, const RenderSettings &settings,
                                           LayerSet layers, const GBuffer &opaque, GeometryCounters &counters,
                                           GeometryWorkspace *workspace)
    : impl_(std::make_unique<Impl>()) {
  Impl &im = *impl_;
  GeometryWorkspace::Buffers &work = (workspace ? *workspace : im.local.emplace()).buffers();
  im.tiles = &work.fragment_tiles;
  im.counts = &work.fragment_counts;
  im.pass.emplace(scene, camera, settings, layers, LayerSet{}, work, PassKind::Blend);
  im.pass->collect_fragments(opaque.depth, settings.transparency, *im.tiles, counters);
  im.counts->assign(size_t(settings.width) * size_t(settings.height), 0);
  const int tile = im.pass->tile_size(), tiles_x = im.pass->tiles_x();
  for (size_t t = 0; t < im.tiles->size(); ++t) {
    const int x0 = int(t % size_t(tiles_x)) * tile, y0 = int(t / size_t(tiles_x)) * tile;
    const int tw = std::min(x0 + tile, settings.width) - x0;
    const std::vector<uint32_t> &offsets = (*im.tiles)[t].offsets;
    for (size_t p = 0; p + 1 < offsets.size(); ++p) {
      const uint32_t n = offsets[p + 1] - offsets[p];
      (*im.counts)[size_t(y0 + int(p) / tw) * size_t(settings.width) + size_t(x0 + int(p) % tw)] = n;
      im.max_count = std::max(im.max_count, n);
    }
  }
}

TransparentFragments::~TransparentFragments() = default;

const std::vector<uint32_t> &TransparentFragments::counts() const { return *impl_->counts; }
uint32_t TransparentFragments::max_count() const { return impl_->max_count; }

void TransparentFragments::resolve_layer(uint32_t k, GBuffer &gbuffer, std::vector<float> &alpha,
                                         GeometryCounters &counters) const {
  impl_->pass->resolve_fragment_layer(*impl_->tiles, k, gbuffer, alpha, counters);
}

struct SampledGeometryPass::Impl {
  std::optional<GeometryPass> pass;
};

SampledGeometryPass::SampledGeometryPass(const Scene &scene, const Camera &camera, const RenderSettings &settings,
                                         LayerSet layers, LayerSet sky_layers, SampleSpan span,
                                         GeometryWorkspace &workspace)
    : impl_(std::make_unique<Impl>()) {
  RenderSettings first = settings;
  first.sample_x = span.x0;
  first.sample_y = span.y0;
  impl_->pass.emplace(scene, camera, first, layers, sky_layers, workspace.buffers(), PassKind::Opaque, span);
  impl_->pass->prepare();
}

SampledGeometryPass::~SampledGeometryPass() = default;

void SampledGeometryPass::render(int sample_x, int sample_y, GBuffer &gbuffer, GeometryCounters &counters) {
  impl_->pass->set_sample(sample_x, sample_y);
  impl_->pass->rasterize(gbuffer, counters);
}

void render_gbuffer(const Scene &scene, const Camera &camera, const RenderSettings &settings, LayerSet layers,
                    GBuffer &gbuffer, GeometryCounters &counters, GeometryWorkspace *workspace, LayerSet sky_layers) {
  GeometryWorkspace local;
  GeometryPass(scene, camera, settings, layers, sky_layers, (workspace ? *workspace : local).buffers())
      .run(gbuffer, counters);
}

} // namespace dsr
