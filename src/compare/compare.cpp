#include "dsr/compare.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <map>
#include <sstream>

#include <nlohmann/json.hpp>

#include "compare/compare_image.hpp"
#include "compare/edge_mask.hpp"
#include "dsr/error.hpp"
#include "limits/memory_budget.hpp"

namespace dsr {

namespace {

// "diffuse.R" -> "diffuse"; "R" -> "" (the beauty's layer, named RGBA in reports).
std::string layer_of(const std::string &channel) {
  const size_t dot = channel.rfind('.');
  return dot == std::string::npos ? std::string() : channel.substr(0, dot);
}

const char *display_name(DisplayEncoding d) {
  return d == DisplayEncoding::Srgb ? "srgb" : d == DisplayEncoding::Gamma22 ? "gamma2.2" : "linear";
}

const char *edge_mask_name(EdgeMask m) {
  return m == EdgeMask::Silhouettes ? "silhouettes" : m == EdgeMask::Triangles ? "triangles" : "none";
}

// The values a channel is compared in, in place: linear floats as read, or display codes.
const float *compared_values(CompareImage &img, int c, const CompareOptions &o, const char *role) {
  ImageChannel &ch = img.channels[size_t(c)];
  if (o.display == DisplayEncoding::Linear) {
    if (ch.code_bits)
      throw Error(img.file.string(), role + std::string(" channel '") + ch.name + "' holds " +
                                         std::to_string(ch.code_bits) +
                                         "-bit display code values, not linear ones: compare it with display "
                                         "srgb or gamma2.2 (an integer image is never taken as linear)");
    return ch.values.data();
  }
  if (ch.encoded) return ch.values.data(); // a channel compared twice
  const double max_code = std::ldexp(1.0, o.display_bits) - 1.0;
  if (ch.code_bits) {
    if (ch.code_bits != o.display_bits)
      throw Error(img.file.string(), role + std::string(" channel '") + ch.name + "' holds " +
                                         std::to_string(ch.code_bits) + "-bit codes, not the " +
                                         std::to_string(o.display_bits) + " bits compared (display_bits)");
    for (float &v : ch.values)
      v = float(std::floor(double(v) * max_code + 0.5)); // already encoded
  } else {
    for (float &v : ch.values)
      v = float(display_code(v, o.display, max_code));
  }
  ch.encoded = true;
  return ch.values.data();
}

// Nearest rank: the smallest value with at least p % of the values at or below it.
double percentile(std::vector<float> &values, double p) {
  if (values.empty()) return 0.0;
  const size_t rank = size_t(std::ceil(p / 100.0 * double(values.size())));
  const size_t k = std::clamp<size_t>(rank, 1, values.size()) - 1;
  std::nth_element(values.begin(), values.begin() + std::ptrdiff_t(k), values.end());
  return values[k];
}

struct Accumulator {
  ErrorStats stats;
  double sum_abs = 0.0, sum_squares = 0.0;
  std::vector<float> errors; // for percentiles, when kept

  void add(double abs_error, double rel_error, int x, int y, bool over_abs, bool over_rel) {
    ++stats.compared;
    sum_abs += abs_error;
    sum_squares += abs_error * abs_error;
    if (abs_error > stats.max_abs || stats.max_abs_x < 0) {
      stats.max_abs = abs_error;
      stats.max_abs_x = x;
      stats.max_abs_y = y;
    }
    stats.max_rel = std::max(stats.max_rel, rel_error);
    stats.over_abs += over_abs;
    stats.over_rel += over_rel;
  }

  ErrorStats finish(double peak, bool with_percentiles) {
    if (stats.compared) {
      stats.mean_abs = sum_abs / double(stats.compared);
      stats.rmse = std::sqrt(sum_squares / double(stats.compared));
    }
    stats.psnr = stats.rmse > 0.0 ? 20.0 * std::log10(peak / stats.rmse) : std::numeric_limits<double>::infinity();
    if (with_percentiles) {
      stats.p50 = percentile(errors, 50.0);
      stats.p90 = percentile(errors, 90.0);
      stats.p99 = percentile(errors, 99.0);
      stats.p999 = percentile(errors, 99.9);
    }
    return stats;
  }
};

nlohmann::ordered_json number_or_inf(double v) {
  return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json("inf");
}

nlohmann::ordered_json stats_json(const ErrorStats &s, bool with_percentiles) {
  nlohmann::ordered_json j;
  j["name"] = s.name;
  j["compared"] = s.compared;
  j["max_abs"] = s.max_abs;
  j["max_abs_at"] = {s.max_abs_x, s.max_abs_y};
  j["max_rel"] = s.max_rel;
  j["mean_abs"] = s.mean_abs;
  j["rmse"] = s.rmse;
  j["psnr"] = number_or_inf(s.psnr);
  if (with_percentiles) j["abs_percentiles"] = {{"p50", s.p50}, {"p90", s.p90}, {"p99", s.p99}, {"p99.9", s.p999}};
  j["over_max_abs"] = s.over_abs;
  j["over_max_rel"] = s.over_rel;
  j["test_nan"] = s.test_nan;
  j["test_inf"] = s.test_inf;
  j["ref_nan"] = s.ref_nan;
  j["ref_inf"] = s.ref_inf;
  return j;
}

std::string format_value(double v) {
  std::ostringstream out;
  out << v;
  return out.str();
}

void check_options(const CompareOptions &o) {
  const bool display = o.display != DisplayEncoding::Linear;
  if (display && (o.max_abs || o.max_rel))
    throw Error("compare", std::string("max_abs and max_rel are linear tolerances; with display ") +
                               display_name(o.display) + " the tolerance is max_codes");
  if (!display && o.max_codes) throw Error("compare", "max_codes needs a display encoding (srgb or gamma2.2)");
  if (o.display_bits != 8 && o.display_bits != 10 && o.display_bits != 16)
    throw Error("compare", "display_bits is " + std::to_string(o.display_bits) + ", not 8, 10 or 16");
  if (o.shift_tolerance < 0 || o.shift_tolerance > 16)
    throw Error("compare", "shift_tolerance is " + std::to_string(o.shift_tolerance) + ", not in [0, 16]");
  if (!(o.edge_depth > 0.0) || !std::isfinite(o.edge_depth))
    throw Error("compare", "edge_depth is " + format_value(o.edge_depth) + ", not a positive number");
  if (!(o.min_compared_percent >= 0.0 && o.min_compared_percent <= 100.0))
    throw Error("compare", "min_compared is " + format_value(o.min_compared_percent) + " %, not in [0, 100]");
  for (const auto &t : {o.max_abs, o.max_rel, o.rmse, o.max_codes, o.allow_pixels})
    if (t && !(*t >= 0.0)) throw Error("compare", "a tolerance is " + format_value(*t) + ", not >= 0");
}

} // namespace

CompareReport compare_images(const std::filesystem::path &test_file, const std::filesystem::path &ref_file,
                             const CompareOptions &o) {
  check_options(o);
  MemoryBudget budget(o.max_memory, "options.max_memory " + format_bytes(o.max_memory));
  CompareImage test = read_compare_image(test_file, budget), ref = read_compare_image(ref_file, budget);
  if (test.width != ref.width || test.height != ref.height)
    throw Error(test_file.string(), "is " + std::to_string(test.width) + "x" + std::to_string(test.height) + ", " +
                                        ref_file.string() + " is " + std::to_string(ref.width) + "x" +
                                        std::to_string(ref.height));
  CompareReport report;
  report.width = ref.width;
  report.height = ref.height;
  report.display = o.display;
  report.display_bits = o.display_bits;
  report.shift_tolerance = o.shift_tolerance;
  report.ignore_edges = o.ignore_edges;
  report.all_pixels = o.all_pixels;
  const int W = report.width, H = report.height;
  const size_t n = size_t(W) * size_t(H);
  report.pixels = n;
  const bool display = o.display != DisplayEncoding::Linear;
  const double peak = display ? std::ldexp(1.0, o.display_bits) - 1.0 : 1.0;

  // Which REF channels, and which TEST channel each is compared with.
  std::vector<std::string> names = o.channels;
  if (names.empty() && display) names = {"R", "G", "B"};
  if (names.empty())
    for (const ImageChannel &c : ref.channels)
      if (!c.integer_id) names.push_back(c.name); // uint channels (ids) are compared only when asked
  std::vector<const float *> test_values, ref_values;
  for (const std::string &ref_name : names) {
    std::string test_name = ref_name;
    for (const auto &[t, r] : o.map)
      if (r == ref_name) test_name = t;
    const int rc = ref.find(ref_name), tc = test.find(test_name);
    if (rc < 0) throw Error(ref_file.string(), "has no channel '" + ref_name + "'");
    if (tc < 0)
      throw Error(test_file.string(), "has no channel '" + test_name + "' (compared with REF's '" + ref_name + "')");
    test_values.push_back(compared_values(test, tc, o, "TEST"));
    ref_values.push_back(compared_values(ref, rc, o, "REF"));
  }

  // What the comparison holds per pixel: each channel's error (for percentiles), the pixel's
  // largest error (twice: report and percentiles), and the counted, mask and compared bytes.
  budget.charge(uint64_t(n) * ((names.size() + 2) * sizeof(float) + 3), ref_file.string(), "the per-pixel errors");
  if (o.keep_values) {
    const size_t kept = std::min<size_t>(names.size(), 3);
    budget.charge(uint64_t(n) * kept * 2 * sizeof(float), ref_file.string(), "the values kept for the report");
    for (size_t k = 0; k < kept; ++k) {
      report.kept_channels.push_back(names[k]);
      report.test_values.emplace_back(test_values[k], test_values[k] + n);
      report.ref_values.emplace_back(ref_values[k], ref_values[k] + n);
    }
  }
  // The pixels counted: those REF covers, unless every pixel is asked for.
  const int alpha = ref.find("A");
  report.ref_has_alpha = alpha >= 0;
  std::vector<uint8_t> counted(n, 1);
  if (!o.all_pixels && alpha >= 0)
    for (size_t i = 0; i < n; ++i)
      counted[i] = ref.channels[size_t(alpha)].values[i] > 0.0f;
  const EdgeMaskResult mask = edge_mask(ref, o.ignore_edges, o.edge_depth);
  report.left_out.depth_rule = mask.depth_rule;

  const int mat = ref.find("id.mat"), inst = ref.find("id.inst");
  const bool by_material = mat >= 0 && ref.channels[size_t(mat)].integer_id;
  const bool by_instance = inst >= 0 && ref.channels[size_t(inst)].integer_id;
  std::map<uint32_t, Accumulator> per_material, per_instance;

  const size_t K = names.size();
  std::vector<Accumulator> per_channel(K);
  std::map<std::string, Accumulator> per_layer;
  Accumulator pixel_error;
  pixel_error.stats.name = "pixel";
  pixel_error.errors.reserve(n);
  std::vector<Accumulator *> layer_of_channel(K); // looked up once, not per pixel (std::map keeps them in place)
  for (size_t k = 0; k < K; ++k) {
    per_channel[k].stats.name = names[k];
    per_channel[k].errors.reserve(n);
    const std::string layer = layer_of(names[k]);
    layer_of_channel[k] = &per_layer[layer];
    layer_of_channel[k]->stats.name = layer.empty() ? "RGBA" : layer;
  }
  const std::optional<double> abs_tolerance = display ? o.max_codes : o.max_abs;
  uint64_t pixels_over_abs = 0, pixels_over_rel = 0;
  report.error.assign(n, 0.0f);
  report.compared.assign(n, 0);
  const int S = o.shift_tolerance;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const size_t i = size_t(y) * size_t(W) + size_t(x);
      if (!counted[i]) continue;
      ++report.pixels_counted;
      switch (mask.rule[i]) {
      case EdgeRule::Kept: break;
      case EdgeRule::Coverage: ++report.left_out.coverage; continue;
      case EdgeRule::Instance: ++report.left_out.instance; continue;
      case EdgeRule::Material: ++report.left_out.material; continue;
      case EdgeRule::Depth: ++report.left_out.depth; continue;
      case EdgeRule::Triangle: ++report.left_out.triangle; continue;
      }
      bool over_abs = false, over_rel = false, nonfinite_over = false, compared = false;
      double largest = 0.0;
      for (size_t k = 0; k < K; ++k) {
        const double t = test_values[k][i], r = ref_values[k][i];
        Accumulator &ch = per_channel[k];
        Accumulator &layer = *layer_of_channel[k];
        for (Accumulator *acc : {&ch, &layer}) {
          acc->stats.test_nan += std::isnan(t);
          acc->stats.test_inf += std::isinf(t);
          acc->stats.ref_nan += std::isnan(r);
          acc->stats.ref_inf += std::isinf(r);
        }
        if (!std::isfinite(t) || !std::isfinite(r)) {
          nonfinite_over = nonfinite_over || std::isfinite(r); // a NaN or inf the reference does not have
          continue;
        }
        // The range of REF over the shift window (its finite values).
        double lo = r, hi = r;
        for (int dy = -S; dy <= S; ++dy)
          for (int dx = -S; dx <= S; ++dx) {
            const int nx = x + dx, ny = y + dy;
            if ((dx | dy) == 0 || nx < 0 || ny < 0 || nx >= W || ny >= H) continue;
            const double v = ref_values[k][size_t(ny) * size_t(W) + size_t(nx)];
            if (!std::isfinite(v)) continue;
            lo = std::min(lo, v);
            hi = std::max(hi, v);
          }
        compared = true;
        const double abs_error = t < lo ? lo - t : t > hi ? t - hi : 0.0;
        const double rel_error = abs_error / std::max(std::abs(r), o.rel_floor);
        const bool a = abs_tolerance && abs_error > *abs_tolerance, b = o.max_rel && rel_error > *o.max_rel;
        ch.add(abs_error, rel_error, x, y, a, b);
        ch.errors.push_back(float(abs_error));
        layer.add(abs_error, rel_error, x, y, a, b);
        largest = std::max(largest, abs_error);
        over_abs = over_abs || a;
        over_rel = over_rel || b;
      }
      if (!compared && !nonfinite_over) { // nothing finite in REF to compare with
        ++report.left_out.nonfinite;
        continue;
      }
      ++report.pixels_compared;
      report.compared[i] = 1;
      report.error[i] = float(largest);
      pixels_over_abs += over_abs || nonfinite_over;
      pixels_over_rel += over_rel || nonfinite_over;
      report.pixels_over += over_abs || over_rel || nonfinite_over;
      pixel_error.add(largest, 0.0, x, y, over_abs, over_rel);
      pixel_error.errors.push_back(float(largest));
      if (by_material) {
        const uint32_t id = ref.channels[size_t(mat)].ids[i];
        per_material[id].add(largest, 0.0, x, y, over_abs, over_rel);
      }
      if (by_instance) {
        const uint32_t id = ref.channels[size_t(inst)].ids[i];
        per_instance[id].add(largest, 0.0, x, y, over_abs, over_rel);
      }
    }
  for (auto &acc : per_channel)
    report.channels.push_back(acc.finish(peak, true));
  for (auto &[name, acc] : per_layer)
    report.layers.push_back(acc.finish(peak, false));
  report.pixel_error = pixel_error.finish(peak, true);
  for (auto *group : {&per_material, &per_instance})
    for (auto &[id, acc] : *group) {
      acc.stats.name = id == 0xFFFFFFFFu ? "none" : std::to_string(id);
      (group == &per_material ? report.materials : report.instances).push_back(acc.finish(peak, false));
    }

  // The verdict: one check per tolerance given.
  if (o.allow_pixels)
    report.pixels_allowed = o.allow_pixels_percent
                                ? uint64_t(std::floor(*o.allow_pixels / 100.0 * double(report.pixels_compared)))
                                : uint64_t(*o.allow_pixels);
  const std::string allowed = std::to_string(report.pixels_allowed) + " allowed";
  auto pixel_check = [&](const char *name, double value, uint64_t over) {
    report.checks.push_back(
        {name, value, over <= report.pixels_allowed,
         std::to_string(over) + " of " + std::to_string(report.pixels_compared) + " compared pixels over, " + allowed});
  };
  if (abs_tolerance) pixel_check(display ? "max_codes" : "max_abs", *abs_tolerance, pixels_over_abs);
  if (o.max_rel) pixel_check("max_rel", *o.max_rel, pixels_over_rel);
  if (o.rmse) {
    const ErrorStats *worst = nullptr;
    for (const ErrorStats &s : report.channels)
      if (!worst || s.rmse > worst->rmse) worst = &s;
    const bool ok = !worst || worst->rmse <= *o.rmse;
    report.checks.push_back(
        {"rmse", *o.rmse, ok,
         worst ? "largest RMSE " + format_value(worst->rmse) + " in " + worst->name : "no channel"});
  }
  if (!report.checks.empty()) {
    const double share =
        report.pixels_counted ? 100.0 * double(report.pixels_compared) / double(report.pixels_counted) : 0.0;
    std::ostringstream detail;
    detail << std::setprecision(4) << share << " % of the " << report.pixels_counted
           << (o.all_pixels || alpha < 0 ? " pixels" : " covered pixels") << " compared";
    if (!report.pixels_counted)
      detail.str("REF covers no pixel (A > 0): nothing to compare (all_pixels counts the background)");
    report.checks.push_back({"min_compared", o.min_compared_percent,
                             report.pixels_counted > 0 && share >= o.min_compared_percent, detail.str()});
  }
  return report;
}

Verdict CompareReport::verdict() const {
  if (checks.empty()) return Verdict::NotChecked;
  for (const Check &c : checks)
    if (!c.passed) return Verdict::Failed;
  return Verdict::Passed;
}

namespace {

std::string check_text(const Check &c) {
  std::ostringstream out;
  out << c.tolerance << " " << c.value << (c.tolerance == "min_compared" ? " %" : "") << ": " << c.detail;
  return out.str();
}

} // namespace

std::string CompareReport::to_json() const {
  nlohmann::ordered_json j;
  j["width"] = width;
  j["height"] = height;
  j["display"] = display_name(display);
  if (display != DisplayEncoding::Linear) j["display_bits"] = display_bits;
  j["shift_tolerance"] = shift_tolerance;
  j["ignore_edges"] = edge_mask_name(ignore_edges);
  j["counted"] = all_pixels ? "all pixels" : ref_has_alpha ? "covered pixels (REF A > 0)" : "all pixels (REF has no A)";
  nlohmann::ordered_json left;
  if (ignore_edges == EdgeMask::Silhouettes) {
    left["coverage"] = left_out.coverage;
    left["instance"] = left_out.instance;
    left["material"] = left_out.material;
    left["depth"] = left_out.depth_rule ? nlohmann::ordered_json(left_out.depth)
                                        : nlohmann::ordered_json("not applied: REF has no Z");
  }
  if (ignore_edges == EdgeMask::Triangles) left["triangle"] = left_out.triangle;
  left["nonfinite"] = left_out.nonfinite;
  j["pixels"] = {{"total", pixels},  {"counted", pixels_counted},     {"compared", pixels_compared},
                 {"left_out", left}, {"over_tolerance", pixels_over}, {"allowed", pixels_allowed}};
  const Verdict v = verdict();
  j["verdict"] = v == Verdict::Passed ? "passed" : v == Verdict::Failed ? "failed" : "not checked";
  j["passed"] = v == Verdict::Passed;
  j["checks"] = nlohmann::ordered_json::array();
  for (const Check &c : checks)
    j["checks"].push_back({{"tolerance", c.tolerance}, {"value", c.value}, {"passed", c.passed}, {"detail", c.detail}});
  j["pixel_error"] = stats_json(pixel_error, true);
  j["channels"] = nlohmann::ordered_json::array();
  for (const ErrorStats &s : channels)
    j["channels"].push_back(stats_json(s, true));
  j["layers"] = nlohmann::ordered_json::array();
  for (const ErrorStats &s : layers)
    j["layers"].push_back(stats_json(s, false));
  for (const auto &[key, group] : {std::pair{"materials", &materials}, std::pair{"instances", &instances}}) {
    j[key] = nlohmann::ordered_json::array();
    for (const ErrorStats &s : *group) {
      nlohmann::ordered_json g = stats_json(s, false);
      g.erase("max_rel");
      g.erase("over_max_rel");
      for (const char *k : {"test_nan", "test_inf", "ref_nan", "ref_inf"})
        g.erase(k);
      j[key].push_back(g);
    }
  }
  // Channel names, file names and glTF names need not be UTF-8: invalid bytes become U+FFFD.
  return j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace);
}

std::string CompareReport::summary() const {
  std::ostringstream out;
  out << width << "x" << height << ", " << display_name(display);
  if (display != DisplayEncoding::Linear) out << " (" << display_bits << "-bit codes)";
  if (shift_tolerance) out << ", shift tolerance " << shift_tolerance;
  out << ": " << pixels_counted << (all_pixels || !ref_has_alpha ? " pixels counted" : " covered pixels") << ", "
      << pixels_compared << " compared";
  if (left_out.total()) {
    out << "; left out";
    if (ignore_edges == EdgeMask::Silhouettes)
      out << " at silhouettes: coverage " << left_out.coverage << ", instance " << left_out.instance << ", material "
          << left_out.material << ", depth " << (left_out.depth_rule ? std::to_string(left_out.depth) : "(no Z)");
    if (ignore_edges == EdgeMask::Triangles) out << " at triangle edges: " << left_out.triangle;
    if (left_out.nonfinite) out << ", non-finite " << left_out.nonfinite;
  }
  out << "\n";
  out << std::left << std::setw(16) << "channel" << std::right << std::setw(11) << "max abs" << std::setw(10) << "at"
      << std::setw(11) << "p99" << std::setw(11) << "max rel" << std::setw(11) << "mean abs" << std::setw(11) << "RMSE"
      << std::setw(8) << "PSNR" << std::setw(10) << "NaN/inf"
      << "\n";
  for (const ErrorStats &s : channels) {
    std::ostringstream at;
    at << s.max_abs_x << "," << s.max_abs_y;
    out << std::left << std::setw(16) << s.name << std::right << std::setprecision(4) << std::setw(11) << s.max_abs
        << std::setw(10) << at.str() << std::setw(11) << s.p99 << std::setw(11) << s.max_rel << std::setw(11)
        << s.mean_abs << std::setw(11) << s.rmse << std::setw(8) << std::setprecision(3) << s.psnr << std::setw(10)
        << (std::to_string(s.test_nan + s.test_inf) + "/" + std::to_string(s.ref_nan + s.ref_inf)) << "\n";
  }
  const Verdict v = verdict();
  if (v == Verdict::NotChecked) {
    out << "no tolerance given: nothing was checked\n";
    return out.str();
  }
  for (const Check &c : checks)
    out << (c.passed ? "  ok      " : "  FAILED  ") << check_text(c) << "\n";
  std::string deciding;
  for (const Check &c : checks)
    if (c.passed == (v == Verdict::Passed))
      deciding += (deciding.empty() ? "" : ", ") + c.tolerance + " " + format_value(c.value);
  out << (v == Verdict::Passed ? "PASSED" : "FAILED") << " (decided by " << deciding << ")\n";
  return out.str();
}

} // namespace dsr
