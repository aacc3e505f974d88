// Run time against error: each benchmark scene rendered under a grid of fast settings, timed, and
// compared with its ground truth (--ground-truth: double-precision shading, no light cut-off,
// ray-traced shadows, 64 stratified samples, box filter) with dsr compare's metrics, and after a
// fixed display chain (the ground truth's auto exposure, PBR Neutral, 8-bit sRGB): RMSE in codes,
// and the share of silhouette pixels (id.inst changes in the ground truth's 3 x 3) over one code.
// The post-AA settings run FXAA in that chain on the spp 1 image; their time includes the whole
// display chain (exposure, tone map, FXAA, encoding), the others' none of it.
// Ambient occlusion on its own scenes: each technique's `ao` layer and its stage's time against
// 512 rays a pixel of the same radius (ao_error: RMSE, PSNR, RMSE near depth discontinuities).
//
//   time_vs_error OUT_DIR [--quick] [--runs 5] [--width W --height H] [--scenes a,b,...]
//                 [--ao-scenes a,b,...]
//
// Writes OUT_DIR/time_vs_error.csv, time_vs_error_ao.csv, time_vs_error.md (a table per scene,
// Pareto front marked), and time_vs_error.png and time_vs_error_ao.png (time against RMSE per
// scene, log-log, the front in red). docs/accuracy.md explains the results.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

#include "bench_scenes.hpp"
#include "dsr/ambient_occlusion.hpp"
#include "dsr/compare.hpp"
#include "dsr/output.hpp"
#include "dsr/post.hpp"
#include "dsr/render.hpp"
#include "dsr/stats.hpp"
#include "util/clock.hpp"

namespace {

using Clock = std::chrono::steady_clock;

struct Setting {
  std::string name;
  float threshold = 1e-4f;
  bool shadows = true;
  bool double_precision = false;
  int spp = 1;
  int tile = 16;
  bool oct16 = false;
  bool position_from_depth = false;
  int shadow_map_size = 0; // > 0: shadow maps of this size instead of rays
  dsr::ShadowFilter shadow_filter = dsr::ShadowFilter::Bilinear;
  dsr::DepthFormat shadow_format = dsr::DepthFormat::Float32;
  int fxaa_preset = 0; // > 0: FXAA in the display chain
};

struct Point {
  std::string scene;
  Setting setting;
  double wall_ms = 0, cpu_ms = 0; // medians
  double rmse = 0, mean_abs = 0, max_rel = 0, share_over = 0;
  double display_rmse = 0, edge_over = 0; // display codes; share of silhouette pixels over one code
  bool pareto = false;
};

// An ambient occlusion setting: its `ao` stage's time and its layer's error against the rays.
struct AoPoint {
  std::string scene, setting;
  double wall_ms = 0, cpu_ms = 0; // the ao stage's, medians
  dsr::AoError error;
  bool pareto = false;
};

std::string number_text(float t) {
  std::ostringstream s;
  s << t;
  return s.str();
}

// The grid: spp x light threshold x shadows, and the other choices one at a time from the default.
std::vector<Setting> settings_grid(bool quick) {
  std::vector<Setting> out;
  const std::vector<int> spps = quick ? std::vector<int>{1, 4} : std::vector<int>{1, 4, 16};
  const std::vector<float> thresholds =
      quick ? std::vector<float>{1e-2f, 1e-4f} : std::vector<float>{1e-2f, 1e-3f, 1e-4f, 1e-5f, 1e-6f};
  for (int spp : spps)
    for (float t : thresholds)
      for (bool shadows : {true, false}) {
        Setting s;
        s.spp = spp;
        s.threshold = t;
        s.shadows = shadows;
        s.name = "spp " + std::to_string(spp) + ", cut-off " + number_text(t) + (shadows ? "" : ", no shadows");
        out.push_back(s);
      }
  const Setting base;
  auto variant = [&](const std::string &name, auto change) {
    Setting s = base;
    change(s);
    s.name = name;
    out.push_back(s);
  };
  variant("double shading", [](Setting &s) { s.double_precision = true; });
  variant("tile 8", [](Setting &s) { s.tile = 8; });
  variant("tile 32", [](Setting &s) { s.tile = 32; });
  variant("oct16 normals", [](Setting &s) { s.oct16 = true; });
  variant("position from depth", [](Setting &s) { s.position_from_depth = true; });
  // The GPU technique instead of rays: 6 maps per point light (64 lights: 384 maps).
  variant("shadow maps 512, bilinear", [](Setting &s) { s.shadow_map_size = 512; });
  variant("shadow maps 1024, pcf3", [](Setting &s) {
    s.shadow_map_size = 1024;
    s.shadow_filter = dsr::ShadowFilter::Pcf;
  });
  variant("shadow maps 512, evsm4", [](Setting &s) {
    s.shadow_map_size = 512;
    s.shadow_filter = dsr::ShadowFilter::Evsm4;
  });
  variant("shadow maps 512, msm", [](Setting &s) {
    s.shadow_map_size = 512;
    s.shadow_filter = dsr::ShadowFilter::Msm;
  });
  variant("shadow maps 512 d16, hard", [](Setting &s) {
    s.shadow_map_size = 512;
    s.shadow_filter = dsr::ShadowFilter::Hard;
    s.shadow_format = dsr::DepthFormat::Unorm16;
  });
  // Post-process anti-aliasing of the spp 1 image, against --spp 4 and the --spp 64 truth.
  for (int preset : {12, 29, 39})
    variant("spp 1, FXAA " + std::to_string(preset), [preset](Setting &s) { s.fxaa_preset = preset; });
  return out;
}

struct AoCase {
  std::string name;
  dsr::AoSettings ao; // its radius is the scene's (ao_radius)
};

// Every technique at its defaults, XeGTAO's four presets, the blur and half resolution, and the
// rays themselves with fewer samples than the reference's 512.
std::vector<AoCase> ao_grid() {
  using dsr::AoMethod;
  std::vector<AoCase> out;
  auto add = [&](const std::string &name, AoMethod method, auto change) {
    AoCase c{name, {}};
    c.ao.method = method;
    change(c.ao);
    out.push_back(c);
  };
  const auto defaults = [](dsr::AoSettings &) {};
  for (int rays : {4, 16, 64})
    add("raytraced, " + std::to_string(rays) + " rays", AoMethod::RayTraced,
        [rays](dsr::AoSettings &a) { a.samples = rays; });
  const struct {
    const char *name;
    int slices, steps;
  } presets[] = {{"low", 1, 2}, {"medium", 2, 2}, {"high", 3, 3}, {"ultra", 9, 3}}; // XeGTAO's
  for (const auto &p : presets)
    add(std::string("gtao ") + p.name, AoMethod::Gtao, [p](dsr::AoSettings &a) {
      a.gtao.slices = p.slices;
      a.gtao.steps = p.steps;
    });
  const struct {
    const char *name;
    AoMethod method;
  } others[] = {{"hbao", AoMethod::Hbao}, {"hbao 2008", AoMethod::Hbao2008}, {"ssao (Crytek)", AoMethod::Ssao}};
  for (const auto &o : others) {
    add(o.name, o.method, defaults);
    add(std::string(o.name) + ", bilateral blur", o.method,
        [](dsr::AoSettings &a) { a.blur.method = dsr::AoBlur::Bilateral; });
  }
  add("gtao high, half resolution", AoMethod::Gtao, [](dsr::AoSettings &a) { a.resolution = dsr::AoResolution::Half; });
  for (const auto &o : others)
    add(std::string(o.name) + ", half resolution", o.method,
        [](dsr::AoSettings &a) { a.resolution = dsr::AoResolution::Half; });
  return out;
}

dsr::RenderSettings render_settings(const std::string &scene, int width, int height) {
  dsr::RenderSettings r;
  r.width = width;
  r.height = height;
  if (scene == "atrium" || scene == "room") r.camera.gltf_camera = "0";
  return r;
}

// The AO radius: the room's 1 m, elsewhere a tenth of the scene's diagonal.
float ao_radius(const std::string &name, const dsr::Scene &scene) {
  return name == "room" ? 1.0f : glm::length(scene.bounds.max - scene.bounds.min) / 10.0f;
}

// 64 point lights without range around the scene (its bounds grown by half on every side), each
// giving 1 lux at 1/20 of the scene's diagonal: local lights, so that the cut-off matters.
std::vector<dsr::Light> benchmark_lights(const dsr::Scene &scene) {
  dsr::Scene grown;
  const glm::vec3 half = 0.5f * (scene.bounds.max - scene.bounds.min);
  grown.bounds.min = scene.bounds.min - half;
  grown.bounds.max = scene.bounds.max + half;
  std::vector<dsr::Light> lights = dsr::bench::point_lights(grown, 64, true);
  const float d = glm::length(scene.bounds.max - scene.bounds.min) / 20.0f;
  for (dsr::Light &l : lights)
    l.intensity = d * d;
  return lights;
}

void write_beauty(const std::filesystem::path &file, const dsr::RenderOutput &out) {
  const dsr::ShadedImage &b = out.beauty;
  dsr::write_exr_channels(file, b.width, b.height,
                          {{"R", b.rgba[0].data()}, {"G", b.rgba[1].data()}, {"B", b.rgba[2].data()}});
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

dsr::RgbImage rgb_of(const dsr::ShadedImage &b) {
  dsr::RgbImage image;
  image.width = b.width;
  image.height = b.height;
  for (size_t c = 0; c < 3; ++c)
    image.rgb[c] = b.rgba[c];
  return image;
}

// The fixed display chain: exposure by `scale`, PBR Neutral, FXAA when the setting asks, sRGB.
dsr::PostChain display_chain(float scale, int fxaa_preset) {
  dsr::PostChain chain;
  dsr::ExposureStage exposure;
  exposure.mode = dsr::ExposureMode::Manual;
  exposure.compensation = std::log2(scale);
  chain.stages.emplace_back(exposure);
  chain.stages.emplace_back(dsr::ToneMapStage{});
  if (fxaa_preset > 0) {
    dsr::FxaaStage fxaa;
    fxaa.preset = fxaa_preset;
    chain.stages.emplace_back(fxaa);
  }
  return chain;
}

// Silhouette pixels: id.inst differs somewhere in the 3 x 3 neighbourhood.
std::vector<bool> silhouettes(const dsr::GBuffer &gb) {
  const int w = gb.width, h = gb.height;
  std::vector<bool> edge(size_t(w) * size_t(h), false);
  const dsr::Plane<uint32_t> &inst = gb.id[1];
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int nx = std::clamp(x + dx, 0, w - 1), ny = std::clamp(y + dy, 0, h - 1);
          if (inst[size_t(ny) * size_t(w) + size_t(nx)] != inst[size_t(y) * size_t(w) + size_t(x)])
            edge[size_t(y) * size_t(w) + size_t(x)] = true;
        }
  return edge;
}

// RMSE of the codes over R, G, B, and the share of edge pixels with a channel over one code.
void display_error(const dsr::PostResult &test, const dsr::PostResult &truth, const std::vector<bool> &edge, Point &p) {
  double sum = 0.0;
  size_t edges = 0, over = 0;
  const size_t n = edge.size();
  for (size_t i = 0; i < n; ++i) {
    int worst = 0;
    for (size_t c = 0; c < 3; ++c) {
      const int d = int(test.display[c][i]) - int(truth.display[c][i]);
      sum += double(d * d);
      worst = std::max(worst, std::abs(d));
    }
    edges += edge[i];
    over += edge[i] && worst > 1;
  }
  p.display_rmse = std::sqrt(sum / double(3 * n));
  p.edge_over = edges ? double(over) / double(edges) : 0.0;
}

double rmse_of(const Point &p) { return p.rmse; }
double rmse_of(const AoPoint &p) { return p.error.rmse; }
const std::string &name_of(const Point &p) { return p.setting.name; }
const std::string &name_of(const AoPoint &p) { return p.setting; }

// On the front: no other setting of the scene is as fast and as accurate, one of the two strictly.
// RMSEs within 1% count as equal (settings that do the same work differ by rounding only), so a
// setting is not on the front for being slower by the last digits of its error.
template <typename P> void mark_pareto(std::vector<P> &points) {
  constexpr double kSameError = 0.01;
  for (P &p : points) {
    p.pareto = true;
    for (const P &q : points)
      if (q.scene == p.scene && &q != &p && q.wall_ms <= p.wall_ms && rmse_of(q) <= rmse_of(p) * (1.0 + kSameError) &&
          (q.wall_ms < p.wall_ms || rmse_of(q) < rmse_of(p) * (1.0 - kSameError)))
        p.pareto = false;
  }
}

void write_csv(const std::filesystem::path &file, const std::vector<Point> &points, int runs) {
  std::ofstream out(file);
  out << "scene,setting,spp,light_threshold,shadows,precision,tile,normals,position,runs,wall_ms_median,cpu_ms_"
         "median,rmse,mean_abs,max_rel,share_over_1e-3,display_rmse_codes,edge_pixels_over_1_code,pareto\n";
  for (const Point &p : points) {
    const Setting &s = p.setting;
    out << p.scene << ",\"" << s.name << "\"," << s.spp << ',' << s.threshold << ','
        << (!s.shadows          ? "off"
            : s.shadow_map_size ? "map " + std::to_string(s.shadow_map_size)
                                : std::string("rays"))
        << ',' << (s.double_precision ? "double" : "float") << ',' << s.tile << ',' << (s.oct16 ? "oct16" : "float32")
        << ',' << (s.position_from_depth ? "depth" : "stored") << ',' << runs << ',' << p.wall_ms << ',' << p.cpu_ms
        << ',' << p.rmse << ',' << p.mean_abs << ',' << p.max_rel << ',' << p.share_over << ',' << p.display_rmse << ','
        << p.edge_over << ',' << (p.pareto ? 1 : 0) << '\n';
  }
}

void write_ao_csv(const std::filesystem::path &file, const std::vector<AoPoint> &points, int runs) {
  std::ofstream out(file);
  out << "scene,setting,runs,ao_wall_ms_median,ao_cpu_ms_median,rmse,psnr_db,edge_rmse,pixels,edge_pixels,pareto\n";
  for (const AoPoint &p : points)
    out << p.scene << ",\"" << p.setting << "\"," << runs << ',' << p.wall_ms << ',' << p.cpu_ms << ',' << p.error.rmse
        << ',' << p.error.psnr_db << ',' << p.error.edge_rmse << ',' << p.error.pixels << ',' << p.error.edge_pixels
        << ',' << (p.pareto ? 1 : 0) << '\n';
}

void write_markdown(const std::filesystem::path &file, std::vector<Point> points, std::vector<AoPoint> ao_points,
                    int width, int height, int runs) {
  std::ofstream out(file);
  out << "# Run time against error\n\n"
      << width << "x" << height << ", " << runs
      << " timed runs per setting (median), all hardware threads; error of the beauty (R, G, B) against "
         "`--ground-truth`; display: after exposure (the truth's auto), PBR Neutral and 8-bit sRGB, RMSE in codes "
         "and the share of silhouette pixels off by more than one code. `*`: on the Pareto front of wall time and "
         "RMSE.\n";
  std::stable_sort(points.begin(), points.end(), [](const Point &a, const Point &b) {
    return a.scene != b.scene ? a.scene < b.scene : a.wall_ms < b.wall_ms;
  });
  std::string scene;
  for (const Point &p : points) {
    if (p.scene != scene) {
      scene = p.scene;
      out << "\n## " << scene
          << "\n\n| | setting | wall ms | CPU ms | RMSE | mean abs | max rel | pixels over 1e-3 | display RMSE | "
             "edges over 1 code |\n"
          << "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|\n";
    }
    char line[256];
    std::snprintf(line, sizeof line, "| %s | %s | %.2f | %.2f | %.3g | %.3g | %.3g | %.2f%% | %.3g | %.1f%% |\n",
                  p.pareto ? "*" : "", p.setting.name.c_str(), p.wall_ms, p.cpu_ms, p.rmse, p.mean_abs, p.max_rel,
                  100.0 * p.share_over, p.display_rmse, 100.0 * p.edge_over);
    out << line;
  }
  if (ao_points.empty()) return;
  out << "\n# Ambient occlusion\n\n"
      << width << "x" << height << ", " << runs
      << " timed runs per setting (median), all hardware threads; the `ao` stage's wall and CPU time; error of the "
         "`ao` layer over the covered pixels against 512 rays a pixel of the same radius, and within "
      << dsr::kAoEdgeBand << " pixels of a depth discontinuity. `*`: on the Pareto front of the stage's wall time "
      << "and RMSE.\n";
  std::stable_sort(ao_points.begin(), ao_points.end(), [](const AoPoint &a, const AoPoint &b) {
    return a.scene != b.scene ? a.scene < b.scene : a.wall_ms < b.wall_ms;
  });
  scene.clear();
  for (const AoPoint &p : ao_points) {
    if (p.scene != scene) {
      scene = p.scene;
      out << "\n## " << scene
          << " (ambient occlusion)\n\n| | setting | ao wall ms | ao CPU ms | RMSE | PSNR dB | edge RMSE |\n"
          << "|---|---|---:|---:|---:|---:|---:|\n";
    }
    char line[256];
    std::snprintf(line, sizeof line, "| %s | %s | %.2f | %.2f | %.4f | %.1f | %.4f |\n", p.pareto ? "*" : "",
                  p.setting.c_str(), p.wall_ms, p.cpu_ms, p.error.rmse, p.error.psnr_db, p.error.edge_rmse);
    out << line;
  }
}

// One panel per scene: wall time (x) against RMSE (y), both log10, decades marked.
template <typename P>
void write_plot(const std::filesystem::path &file, const std::vector<P> &points, const std::vector<std::string> &scenes,
                const std::string &time_label, const std::string &error_label) {
  const int pw = 560, ph = 420, cols = 2, rows = int(scenes.size() + 1) / 2;
  const int left = 70, right = 20, top = 40, bottom = 50;
  OIIO::ImageBuf img(OIIO::ImageSpec(pw * cols, ph * rows, 3, OIIO::TypeDesc::FLOAT));
  OIIO::ImageBufAlgo::fill(img, {1.0f, 1.0f, 1.0f});
  const char *font = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";
  const float black[3] = {0, 0, 0}, grey[3] = {0.6f, 0.6f, 0.6f}, light[3] = {0.9f, 0.9f, 0.9f},
              red[3] = {0.85f, 0.1f, 0.1f};
  for (size_t k = 0; k < scenes.size(); ++k) {
    const int ox = int(k % 2) * pw, oy = int(k / 2) * ph;
    std::vector<const P *> ps;
    for (const P &p : points)
      if (p.scene == scenes[k]) ps.push_back(&p);
    if (ps.empty()) continue;
    double t0 = 1e30, t1 = 0, e0 = 1e30, e1 = 0;
    for (const P *p : ps) {
      t0 = std::min(t0, p->wall_ms), t1 = std::max(t1, p->wall_ms);
      e0 = std::min(e0, std::max(rmse_of(*p), 1e-7)), e1 = std::max(e1, std::max(rmse_of(*p), 1e-7));
    }
    const double lt0 = std::floor(std::log10(t0)), lt1 = std::ceil(std::log10(t1) + 1e-9);
    const double le0 = std::floor(std::log10(e0)), le1 = std::ceil(std::log10(e1) + 1e-9);
    const int x0 = ox + left, x1 = ox + pw - right, y0 = oy + top, y1 = oy + ph - bottom;
    auto px = [&](double t) { return x0 + int((std::log10(t) - lt0) / std::max(lt1 - lt0, 1.0) * (x1 - x0)); };
    auto py = [&](double e) {
      return y1 - int((std::log10(std::max(e, 1e-7)) - le0) / std::max(le1 - le0, 1.0) * (y1 - y0));
    };
    for (double d = lt0; d <= lt1; d += 1) {
      const int x = px(std::pow(10.0, d));
      OIIO::ImageBufAlgo::render_line(img, x, y0, x, y1, light);
      OIIO::ImageBufAlgo::render_text(img, x - 12, y1 + 18, number_text(float(std::pow(10.0, d))), 13, font, black);
    }
    for (double d = le0; d <= le1; d += 1) {
      const int y = py(std::pow(10.0, d));
      OIIO::ImageBufAlgo::render_line(img, x0, y, x1, y, light);
      OIIO::ImageBufAlgo::render_text(img, ox + 8, y + 4, number_text(float(std::pow(10.0, d))), 13, font, black);
    }
    OIIO::ImageBufAlgo::render_box(img, x0, y0, x1, y1, black);
    OIIO::ImageBufAlgo::render_text(img, x0, oy + 24, scenes[k], 18, font, black);
    OIIO::ImageBufAlgo::render_text(img, x0 + 120, y1 + 40, time_label, 14, font, black);
    OIIO::ImageBufAlgo::render_text(img, x1 - 200, oy + 24, error_label, 14, font, black);
    std::vector<const P *> front;
    for (const P *p : ps) {
      const int x = px(p->wall_ms), y = py(rmse_of(*p));
      OIIO::ImageBufAlgo::render_box(img, x - 3, y - 3, x + 3, y + 3, p->pareto ? red : grey, true);
      if (p->pareto) front.push_back(p);
    }
    std::sort(front.begin(), front.end(), [](const P *a, const P *b) { return a->wall_ms < b->wall_ms; });
    for (size_t i = 0; i < front.size(); ++i) {
      const int x = px(front[i]->wall_ms), y = py(rmse_of(*front[i]));
      if (i + 1 < front.size())
        OIIO::ImageBufAlgo::render_line(img, x, y, px(front[i + 1]->wall_ms), py(rmse_of(*front[i + 1])), red);
      OIIO::ImageBufAlgo::render_text(img, x + 6, y - 4, name_of(*front[i]), 11, font, red);
    }
  }
  if (!img.write(file.string())) throw std::runtime_error(file.string() + ": " + img.geterror());
}

// Each AO setting of `name`'s scene against 512 rays a pixel: no shadows, a unit ambient light.
std::vector<AoPoint> measure_ao(const std::string &name, int width, int height, int runs) {
  const auto file = dsr::bench::scene_file(name);
  if (!file) {
    std::cerr << "time_vs_error: " << name << " not found; skipped\n";
    return {};
  }
  const dsr::Scene scene = dsr::load_gltf(*file);
  std::unique_ptr<dsr::RayScene> bvh;
  dsr::RenderSettings base = render_settings(name, width, height);
  base.lighting.shadows = dsr::ShadowMethod::None;
  base.lighting.ambient = glm::vec3(1.0f);
  dsr::RenderSettings reference = base;
  reference.lighting.ao.method = dsr::AoMethod::RayTraced;
  reference.lighting.ao.samples = 512;
  reference.lighting.ao.radius = ao_radius(name, scene);
  dsr::RenderStats stats;
  const dsr::RenderOutput truth = dsr::render(scene, reference, stats, {nullptr, &bvh});
  std::vector<AoPoint> points;
  for (const AoCase &c : ao_grid()) {
    dsr::RenderSettings r = base;
    r.lighting.ao = c.ao;
    r.lighting.ao.radius = reference.lighting.ao.radius;
    const dsr::RenderOutput test = dsr::render(scene, r, stats, {nullptr, &bvh}); // also the warm-up run
    AoPoint p{name, c.name, 0.0, 0.0, {}};
    p.error = dsr::ao_error(test.beauty.ao, truth.beauty.ao, test.gbuffer, test.camera);
    std::vector<double> wall, cpu;
    for (int i = 0; i < runs; ++i) {
      dsr::RenderStats run_stats;
      dsr::render(scene, r, run_stats, {nullptr, &bvh});
      wall.push_back(run_stats.stages.at("ao").wall_ms);
      cpu.push_back(run_stats.stages.at("ao").cpu_ms);
    }
    p.wall_ms = median(wall);
    p.cpu_ms = median(cpu);
    points.push_back(p);
  }
  return points;
}

} // namespace

int main(int argc, char **argv) {
  CLI::App app("dsr run time against error: fast settings measured against --ground-truth");
  std::string out_dir, scene_list = "atrium,Igea,DamagedHelmet,MetalRoughSpheresNoTextures",
                       ao_scene_list = "room,Igea";
  bool quick = false;
  int runs = 5, width = 0, height = 0;
  app.add_option("out", out_dir, "folder for time_vs_error.csv, .md and .png")->required();
  app.add_flag("--quick", quick, "a smaller grid at 128x72 (under 2 minutes)");
  app.add_option("--runs", runs, "timed runs per setting; the median is reported (default 5)")
      ->check(CLI::Range(1, 100));
  app.add_option("--width", width, "image width (default 320, 128 with --quick)");
  app.add_option("--height", height, "image height (default 180, 72 with --quick)");
  app.add_option("--scenes", scene_list, "comma-separated benchmark scenes (empty: none)");
  app.add_option("--ao-scenes", ao_scene_list,
                 "comma-separated scenes of the ambient occlusion settings (empty: none)");
  CLI11_PARSE(app, argc, argv);
  if (width == 0) width = quick ? 128 : 320;
  if (height == 0) height = quick ? 72 : 180;
  auto split = [](const std::string &text) {
    std::vector<std::string> names;
    std::istringstream list(text);
    for (std::string s; std::getline(list, s, ',');)
      if (!s.empty()) names.push_back(s);
    return names;
  };
  const std::vector<std::string> scenes = split(scene_list), ao_scenes = split(ao_scene_list);

  const std::filesystem::path out = out_dir, images = out / "images";
  std::filesystem::create_directories(images);
  const std::vector<Setting> grid = settings_grid(quick);
  std::vector<Point> points;
  std::vector<AoPoint> ao_points;
  std::vector<std::string> rendered, ao_rendered;
  const auto start = Clock::now();
  try {
    for (const std::string &name : scenes) {
      const auto file = dsr::bench::scene_file(name);
      if (!file) {
        std::cerr << "time_vs_error: " << name << " not found under scenes/ or $DSR_SCENES; skipped\n";
        continue;
      }
      const dsr::Scene scene = dsr::load_gltf(*file);
      std::unique_ptr<dsr::RayScene> bvh; // built by the first render, reused: a per-scene cost, not per frame
      dsr::RenderSettings truth = render_settings(name, width, height);
      const std::vector<dsr::Light> lights = benchmark_lights(scene);
      truth.spp = 64;
      truth.lighting.precision = dsr::ShadingPrecision::Double;
      truth.lighting.light_threshold = 0.0f;
      truth.aovs = {dsr::Layer::Id};
      dsr::RenderStats stats;
      const auto truth_file = images / (name + "_ground_truth.exr");
      const dsr::RenderOutput truth_out = dsr::render(scene, truth, stats, {&lights, &bvh});
      write_beauty(truth_file, truth_out);
      const dsr::RgbImage truth_rgb = rgb_of(truth_out.beauty);
      dsr::ExposureStage auto_exposure;
      const float scale = dsr::expose(auto_exposure, truth_rgb).scale;
      const dsr::PostResult truth_display = dsr::apply_post_chain(display_chain(scale, 0), truth_rgb);
      const std::vector<bool> edge = silhouettes(truth_out.gbuffer);
      std::cerr << name << ": ground truth in " << std::chrono::duration<double>(Clock::now() - start).count()
                << " s since start\n";
      for (size_t k = 0; k < grid.size(); ++k) {
        const Setting &s = grid[k];
        dsr::RenderSettings r = render_settings(name, width, height);
        r.spp = s.spp;
        r.lighting.light_threshold = s.threshold;
        r.lighting.shadows = !s.shadows          ? dsr::ShadowMethod::None
                             : s.shadow_map_size ? dsr::ShadowMethod::ShadowMap
                                                 : dsr::ShadowMethod::RayTraced;
        r.lighting.shadow_map.size = std::max(s.shadow_map_size, 16);
        r.lighting.shadow_map.filter = s.shadow_filter;
        r.lighting.shadow_map.format = s.shadow_format;
        r.lighting.precision = s.double_precision ? dsr::ShadingPrecision::Double : dsr::ShadingPrecision::Float;
        r.lighting.tile = s.tile;
        r.gbuffer_format.normals = s.oct16 ? dsr::NormalEncoding::Octahedral16 : dsr::NormalEncoding::Float32;
        r.gbuffer_format.position =
            s.position_from_depth ? dsr::PositionSource::FromDepth : dsr::PositionSource::Stored;
        const auto test_file = images / (name + "_" + std::to_string(k) + ".exr");
        const dsr::RenderOutput test_out = dsr::render(scene, r, stats, {&lights, &bvh}); // also the warm-up run
        write_beauty(test_file, test_out);
        const dsr::PostChain chain = display_chain(scale, s.fxaa_preset);
        const dsr::PostResult test_display = dsr::apply_post_chain(chain, rgb_of(test_out.beauty));
        std::vector<double> wall, cpu;
        for (int i = 0; i < runs; ++i) {
          dsr::RenderStats run_stats;
          const double cpu0 = dsr::process_cpu_ms();
          const auto t0 = Clock::now();
          const dsr::RenderOutput run = dsr::render(scene, r, run_stats, {&lights, &bvh});
          if (s.fxaa_preset > 0) dsr::apply_post_chain(chain, rgb_of(run.beauty));
          wall.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
          cpu.push_back(dsr::process_cpu_ms() - cpu0);
        }
        dsr::CompareOptions compare;
        compare.max_rel = 1e-3;
        compare.all_pixels = true; // the error over the whole frame, as the table has always given it
        const dsr::CompareReport report = dsr::compare_images(test_file, truth_file, compare);
        Point p{name, s, median(wall), median(cpu)};
        for (const dsr::ErrorStats &e : report.layers) { // the beauty's R, G, B together
          p.rmse = e.rmse;
          p.mean_abs = e.mean_abs;
          p.max_rel = e.max_rel;
        }
        p.share_over = report.pixels_compared ? double(report.pixels_over) / double(report.pixels_compared) : 0.0;
        display_error(test_display, truth_display, edge, p);
        points.push_back(p);
      }
      rendered.push_back(name);
    }
    for (const std::string &name : ao_scenes) {
      std::vector<AoPoint> scene_points = measure_ao(name, width, height, runs);
      if (!scene_points.empty()) ao_rendered.push_back(name);
      ao_points.insert(ao_points.end(), scene_points.begin(), scene_points.end());
      std::cerr << name << ": ambient occlusion done " << std::chrono::duration<double>(Clock::now() - start).count()
                << " s since start\n";
    }
  } catch (const std::exception &e) {
    std::cerr << "time_vs_error: " << e.what() << '\n';
    return 2;
  }
  mark_pareto(points);
  mark_pareto(ao_points);
  write_csv(out / "time_vs_error.csv", points, runs);
  write_ao_csv(out / "time_vs_error_ao.csv", ao_points, runs);
  write_markdown(out / "time_vs_error.md", points, ao_points, width, height, runs);
  write_plot(out / "time_vs_error.png", points, rendered, "wall time per frame, ms (median)", "RMSE vs ground truth");
  write_plot(out / "time_vs_error_ao.png", ao_points, ao_rendered, "ao stage wall time, ms (median)",
             "AO RMSE vs 512 rays");
  std::cerr << "time_vs_error: " << points.size() + ao_points.size() << " points in "
            << std::chrono::duration<double>(Clock::now() - start).count() << " s; wrote " << out / "time_vs_error.*"
            << '\n';
  return 0;
}
