#include "dsr/compare.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <limits>
#include <map>
#include <sstream>

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>
#include <glm/glm.hpp>
#include <nlohmann/json.hpp>

#include "dsr/error.hpp"
#include "dsr/limits.hpp"
#include "output/atomic_file.hpp"

namespace dsr {

namespace {

struct Image {
  OIIO::ImageSpec spec;
  std::vector<float> pixels; // interleaved, spec.nchannels per pixel

  int channel(const std::string &name) const {
    for (int c = 0; c < spec.nchannels; ++c)
      if (spec.channel_name(c) == name) return c;
    return -1;
  }
};

// OpenEXR allocates each header attribute at the size its header declares before reading it:
// a 4 kB file that declares a 2 GB attribute makes it allocate 2 GB. The headers are walked here
// first (OpenEXR file layout: magic, version, then per part attributes "name\0type\0" + int32
// size + value up to an empty name) and a size beyond the end of the file is refused.
void check_exr_headers(const std::filesystem::path &file) {
  std::ifstream in(file, std::ios::binary);
  const uint64_t file_size = std::filesystem::file_size(file);
  uint32_t magic = 0, version = 0;
  in.read(reinterpret_cast<char *>(&magic), 4).read(reinterpret_cast<char *>(&version), 4);
  if (!in || magic != 20000630u) return; // not OpenEXR: OpenImageIO says what it is
  const bool multipart = version & 0x1000;
  auto read_name = [&](std::string &name) {
    name.clear();
    for (char c; in.get(c) && c != '\0';)
      if (name.size() < 256) name.push_back(c);
    return bool(in);
  };
  for (std::string name, type;;) {
    if (!read_name(name)) return; // truncated: OpenEXR reports it
    if (name.empty()) {
      if (!multipart || in.peek() == 0) return; // end of the (last) header
      continue;
    }
    int32_t size = 0;
    if (!read_name(type) || !in.read(reinterpret_cast<char *>(&size), 4)) return;
    const uint64_t at = uint64_t(in.tellg());
    if (size < 0 || uint64_t(size) > file_size - std::min(at, file_size))
      throw Error(file.string(), "header attribute '" + name + "' declares " + std::to_string(size) +
                                     " bytes, more than the file holds after it");
    in.seekg(size, std::ios::cur);
  }
}

Image read_image(const std::filesystem::path &file, MemoryBudget &budget) {
  check_exr_headers(file);
  auto in = OIIO::ImageInput::open(file.string());
  if (!in) throw Error(file.string(), "cannot read: " + OIIO::geterror());
  Image img;
  img.spec = in->spec();
  if (img.spec.width <= 0 || img.spec.height <= 0 || img.spec.nchannels <= 0)
    throw Error(file.string(), "has no pixels (" + std::to_string(img.spec.width) + "x" +
                                   std::to_string(img.spec.height) + ", " + std::to_string(img.spec.nchannels) +
                                   " channels)");
  const uint64_t bytes =
      uint64_t(img.spec.width) * uint64_t(img.spec.height) * uint64_t(img.spec.nchannels) * sizeof(float);
  const std::string what = "a " + std::to_string(img.spec.width) + "x" + std::to_string(img.spec.height) +
                           " image of " + std::to_string(img.spec.nchannels) + " channels";
  const uint64_t file_bytes = std::filesystem::file_size(file);
  if (bytes > file_bytes * kMaxImageExpansion + kExpansionAllowance)
    throw Error(file.string(), what + " cannot come from a file of " + format_bytes(file_bytes) +
                                   ": the header claims more pixels than the file can hold");
  budget.charge(bytes, file.string(), what);
  img.pixels.resize(size_t(img.spec.width) * size_t(img.spec.height) * size_t(img.spec.nchannels));
  if (!in->read_image(0, 0, 0, img.spec.nchannels, OIIO::TypeDesc::FLOAT, img.pixels.data()))
    throw Error(file.string(), "cannot read pixels: " + in->geterror());
  return img;
}

// uint channels (dsr's id.*) exactly, not through float.
std::vector<uint32_t> read_uint_channel(const std::filesystem::path &file, int channel, size_t n) {
  auto in = OIIO::ImageInput::open(file.string());
  std::vector<uint32_t> out(n);
  if (!in || !in->read_image(0, 0, channel, channel + 1, OIIO::TypeDesc::UINT32, out.data()))
    throw Error(file.string(), "cannot read channel " + std::to_string(channel));
  return out;
}

// "diffuse.R" -> "diffuse"; "R" -> "" (the beauty's layer, named RGBA in reports).
std::string layer_of(const std::string &channel) {
  const size_t dot = channel.rfind('.');
  return dot == std::string::npos ? std::string() : channel.substr(0, dot);
}

struct Accumulator {
  ErrorStats stats;
  double sum_abs = 0.0, sum_squares = 0.0;

  void add(double abs_error, double rel_error, int x, int y, const CompareOptions &o) {
    ++stats.compared;
    sum_abs += abs_error;
    sum_squares += abs_error * abs_error;
    if (abs_error > stats.max_abs || stats.max_abs_x < 0) {
      stats.max_abs = abs_error;
      stats.max_abs_x = x;
      stats.max_abs_y = y;
    }
    stats.max_rel = std::max(stats.max_rel, rel_error);
    if (o.max_abs && abs_error > *o.max_abs) ++stats.over_abs;
    if (o.max_rel && rel_error > *o.max_rel) ++stats.over_rel;
  }

  ErrorStats finish() {
    if (stats.compared) {
      stats.mean_abs = sum_abs / double(stats.compared);
      stats.rmse = std::sqrt(sum_squares / double(stats.compared));
    }
    stats.psnr = stats.rmse > 0.0 ? 20.0 * std::log10(1.0 / stats.rmse) : std::numeric_limits<double>::infinity();
    return stats;
  }
};

nlohmann::ordered_json stats_json(const ErrorStats &s) {
  nlohmann::ordered_json j;
  j["name"] = s.name;
  j["compared"] = s.compared;
  j["max_abs"] = s.max_abs;
  j["max_abs_at"] = {s.max_abs_x, s.max_abs_y};
  j["max_rel"] = s.max_rel;
  j["mean_abs"] = s.mean_abs;
  j["rmse"] = s.rmse;
  j["psnr"] = std::isfinite(s.psnr) ? nlohmann::ordered_json(s.psnr) : nlohmann::ordered_json("inf");
  j["over_max_abs"] = s.over_abs;
  j["over_max_rel"] = s.over_rel;
  j["test_nan"] = s.test_nan;
  j["test_inf"] = s.test_inf;
  j["ref_nan"] = s.ref_nan;
  j["ref_inf"] = s.ref_inf;
  return j;
}

} // namespace

CompareReport compare_images(const std::filesystem::path &test_file, const std::filesystem::path &ref_file,
                             const CompareOptions &o) {
  MemoryBudget budget(o.max_memory, "--max-memory " + format_bytes(o.max_memory));
  const Image test = read_image(test_file, budget), ref = read_image(ref_file, budget);
  if (test.spec.width != ref.spec.width || test.spec.height != ref.spec.height)
    throw Error(test_file.string(), "is " + std::to_string(test.spec.width) + "x" + std::to_string(test.spec.height) +
                                        ", " + ref_file.string() + " is " + std::to_string(ref.spec.width) + "x" +
                                        std::to_string(ref.spec.height));
  CompareReport report;
  report.width = ref.spec.width;
  report.height = ref.spec.height;
  const size_t n = size_t(report.width) * size_t(report.height);
  report.pixels = n;

  // Which REF channels, and which TEST channel each is compared with.
  std::vector<std::string> names = o.channels;
  if (names.empty())
    for (int c = 0; c < ref.spec.nchannels; ++c)
      if (ref.spec.channelformat(c).basetype == OIIO::TypeDesc::FLOAT ||
          ref.spec.channelformat(c).basetype == OIIO::TypeDesc::HALF)
        names.push_back(ref.spec.channel_name(c)); // uint channels (ids) are compared only when asked
  std::vector<std::pair<int, int>> pairs;          // (test channel, ref channel)
  for (const std::string &ref_name : names) {
    std::string test_name = ref_name;
    for (const auto &[t, r] : o.map)
      if (r == ref_name) test_name = t;
    const int rc = ref.channel(ref_name), tc = test.channel(test_name);
    if (rc < 0) throw Error(ref_file.string(), "has no channel '" + ref_name + "'");
    if (tc < 0)
      throw Error(test_file.string(), "has no channel '" + test_name + "' (compared with REF's '" + ref_name + "')");
    pairs.emplace_back(tc, rc);
  }

  // --ignore-edges: REF's id layer marks where coverage may legitimately differ.
  std::vector<bool> ignored(n, false);
  if (o.ignore_edges) {
    const int inst = ref.channel("id.inst"), prim = ref.channel("id.prim");
    if (inst < 0 || prim < 0) throw Error(ref_file.string(), "--ignore-edges needs REF's id.inst and id.prim channels");
    const std::vector<uint32_t> a = read_uint_channel(ref_file, inst, n), b = read_uint_channel(ref_file, prim, n);
    const int W = report.width, H = report.height;
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        const size_t i = size_t(y) * size_t(W) + size_t(x);
        for (int dy = -1; dy <= 1 && !ignored[i]; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const int nx = x + dx, ny = y + dy;
            if (nx < 0 || ny < 0 || nx >= W || ny >= H) continue;
            const size_t j = size_t(ny) * size_t(W) + size_t(nx);
            if (a[j] != a[i] || b[j] != b[i]) {
              ignored[i] = true;
              break;
            }
          }
        report.pixels_ignored_edges += ignored[i];
      }
  }

  std::vector<Accumulator> per_channel(pairs.size());
  std::map<std::string, Accumulator> per_layer;
  report.error.assign(n, 0.0f);
  for (size_t k = 0; k < pairs.size(); ++k) {
    per_channel[k].stats.name = names[k];
    const std::string layer = layer_of(names[k]);
    per_layer[layer].stats.name = layer.empty() ? "RGBA" : layer;
  }
  const size_t tn = size_t(test.spec.nchannels), rn = size_t(ref.spec.nchannels);
  for (size_t i = 0; i < n; ++i) {
    bool over = false, compared = false;
    for (size_t k = 0; k < pairs.size(); ++k) {
      const double t = test.pixels[i * tn + size_t(pairs[k].first)], r = ref.pixels[i * rn + size_t(pairs[k].second)];
      Accumulator &ch = per_channel[k];
      Accumulator &layer = per_layer[layer_of(names[k])];
      for (Accumulator *acc : {&ch, &layer}) {
        acc->stats.test_nan += std::isnan(t);
        acc->stats.test_inf += std::isinf(t);
        acc->stats.ref_nan += std::isnan(r);
        acc->stats.ref_inf += std::isinf(r);
      }
      if (ignored[i]) continue;
      if (!std::isfinite(t) || !std::isfinite(r)) {
        over = over || (std::isfinite(r) && (o.max_abs || o.max_rel)); // a NaN or inf the reference does not have
        continue;
      }
      compared = true;
      const double abs_error = std::abs(t - r), rel_error = abs_error / std::max(std::abs(r), o.rel_floor);
      const int x = int(i % size_t(report.width)), y = int(i / size_t(report.width));
      ch.add(abs_error, rel_error, x, y, o);
      layer.add(abs_error, rel_error, x, y, o);
      report.error[i] = std::max(report.error[i], float(abs_error));
      over = over || (o.max_abs && abs_error > *o.max_abs) || (o.max_rel && rel_error > *o.max_rel);
    }
    report.pixels_compared += compared;
    report.pixels_over += over;
  }
  for (auto &acc : per_channel)
    report.channels.push_back(acc.finish());
  for (auto &[name, acc] : per_layer)
    report.layers.push_back(acc.finish());

  // Verdict.
  if (o.allow_pixels)
    report.pixels_allowed = o.allow_pixels_percent
                                ? uint64_t(std::floor(*o.allow_pixels / 100.0 * double(report.pixels_compared)))
                                : uint64_t(*o.allow_pixels);
  if ((o.max_abs || o.max_rel) && report.pixels_over > report.pixels_allowed)
    report.failures.push_back(std::to_string(report.pixels_over) + " pixels over --max-abs/--max-rel (" +
                              std::to_string(report.pixels_allowed) + " allowed)");
  if (o.rmse)
    for (const ErrorStats &s : report.channels)
      if (s.rmse > *o.rmse) {
        std::ostringstream line;
        line << s.name << ": RMSE " << s.rmse << " over --rmse " << *o.rmse;
        report.failures.push_back(line.str());
      }
  return report;
}

std::string CompareReport::to_json() const {
  nlohmann::ordered_json j;
  j["width"] = width;
  j["height"] = height;
  j["pixels"] = {{"total", pixels},
                 {"compared", pixels_compared},
                 {"ignored_edges", pixels_ignored_edges},
                 {"over_tolerance", pixels_over},
                 {"allowed", pixels_allowed}};
  j["passed"] = passed();
  j["failures"] = failures;
  j["channels"] = nlohmann::ordered_json::array();
  for (const ErrorStats &s : channels)
    j["channels"].push_back(stats_json(s));
  j["layers"] = nlohmann::ordered_json::array();
  for (const ErrorStats &s : layers)
    j["layers"].push_back(stats_json(s));
  // Channel names, file names and glTF names need not be UTF-8: invalid bytes become U+FFFD.
  return j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace);
}

std::string CompareReport::summary() const {
  std::ostringstream out;
  out << width << "x" << height << ", " << pixels_compared << " pixels compared";
  if (pixels_ignored_edges) out << ", " << pixels_ignored_edges << " left out at id edges";
  out << "\n";
  out << std::left << std::setw(16) << "channel" << std::right << std::setw(12) << "max abs" << std::setw(12) << "at"
      << std::setw(12) << "max rel" << std::setw(12) << "mean abs" << std::setw(12) << "RMSE" << std::setw(9) << "PSNR"
      << std::setw(10) << "NaN/inf"
      << "\n";
  for (const ErrorStats &s : channels) {
    std::ostringstream at;
    at << s.max_abs_x << "," << s.max_abs_y;
    out << std::left << std::setw(16) << s.name << std::right << std::setprecision(4) << std::setw(12) << s.max_abs
        << std::setw(12) << at.str() << std::setw(12) << s.max_rel << std::setw(12) << s.mean_abs << std::setw(12)
        << s.rmse << std::setw(9) << std::setprecision(3) << s.psnr << std::setw(10)
        << (std::to_string(s.test_nan + s.test_inf) + "/" + std::to_string(s.ref_nan + s.ref_inf)) << "\n";
  }
  if (passed()) {
    out << "PASSED";
    if (pixels_over) out << " (" << pixels_over << " pixels over tolerance, " << pixels_allowed << " allowed)";
    out << "\n";
  } else {
    for (const std::string &f : failures)
      out << "FAILED: " << f << "\n";
  }
  return out.str();
}

namespace {

// Matplotlib's viridis (perceptually uniform, ordered dark to bright) at 9 stops, linearly
// interpolated between them.
glm::vec3 viridis(float t) {
  static const float stops[9][3] = {{0.267f, 0.005f, 0.329f}, {0.283f, 0.141f, 0.458f}, {0.254f, 0.265f, 0.530f},
                                    {0.207f, 0.372f, 0.553f}, {0.164f, 0.471f, 0.558f}, {0.128f, 0.567f, 0.551f},
                                    {0.135f, 0.659f, 0.518f}, {0.477f, 0.821f, 0.318f}, {0.993f, 0.906f, 0.144f}};
  t = std::clamp(std::isfinite(t) ? t : 0.0f, 0.0f, 1.0f) * 8.0f;
  const int k = std::min(int(t), 7);
  const float f = t - float(k);
  return glm::mix(glm::vec3(stops[k][0], stops[k][1], stops[k][2]),
                  glm::vec3(stops[k + 1][0], stops[k + 1][1], stops[k + 1][2]), f);
}

} // namespace

void write_heatmap(const std::filesystem::path &file, const CompareReport &report) {
  const int W = report.width, H = report.height;
  const std::string ext = file.extension().string();
  OIIO::ImageBuf buf;
  if (ext == ".exr") {
    buf.reset(OIIO::ImageSpec(W, H, 1, OIIO::TypeDesc::FLOAT));
    buf.set_pixels(OIIO::ROI(0, W, 0, H, 0, 1, 0, 1), OIIO::TypeDesc::FLOAT, report.error.data());
    buf.specmod().channelnames = {"error"};
  } else if (ext == ".png") {
    const float top = *std::max_element(report.error.begin(), report.error.end());
    const int legend = 40; // a colour bar from 0 to the largest error, with its numbers
    buf.reset(OIIO::ImageSpec(W, H + legend, 3, OIIO::TypeDesc::FLOAT));
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        const glm::vec3 c = viridis(top > 0.0f ? report.error[size_t(y) * size_t(W) + size_t(x)] / top : 0.0f);
        buf.setpixel(x, y, &c[0]);
      }
    for (int y = H; y < H + legend; ++y)
      for (int x = 0; x < W; ++x) {
        const glm::vec3 c = y < H + 12 ? viridis(float(x) / float(std::max(1, W - 1))) : glm::vec3(1.0f);
        buf.setpixel(x, y, &c[0]);
      }
    std::ostringstream hi;
    hi << std::setprecision(3) << top;
    const float black[3] = {0.0f, 0.0f, 0.0f};
    const char *font = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";
    const int size = 14;
    if (!OIIO::ImageBufAlgo::render_text(buf, 2, H + legend - 8, "0", size, font, black) ||
        !OIIO::ImageBufAlgo::render_text(buf, std::max(2, W - 8 * int(hi.str().size()) - 4), H + legend - 8, hi.str(),
                                         size, font, black) ||
        !OIIO::ImageBufAlgo::render_text(buf, std::max(24, W / 2 - 60), H + legend - 8, "absolute error", size, font,
                                         black))
      throw Error(file.string(), "cannot draw the legend: " + buf.geterror() + " (needs fonts-dejavu-core)");
  } else {
    throw Error(file.string(), "a heat map is .png or .exr");
  }
  write_atomically(file, [&](const std::filesystem::path &tmp) {
    if (!buf.write(tmp.string(), ext == ".png" ? OIIO::TypeDesc::UINT8 : OIIO::TypeDesc::FLOAT))
      throw Error(file.string(), "cannot write the heat map: " + buf.geterror());
  });
}

} // namespace dsr
