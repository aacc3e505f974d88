// The post chain: parsed once from JSON or its compact form into typed stages, run in order,
// each stage's output kept as a layer, the last encoded for display at 8 bits.
#include <cmath>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>
#include <tbb/parallel_for.h>

#include "dsr/error.hpp"
#include "dsr/post.hpp"

namespace dsr {
namespace {

using nlohmann::json;

constexpr int kMaxBloomLevels = 12;
constexpr float kMaxBloomSigma = 64.0f; // pixels

// The stage's name in a chain and the parameter a bare word of the compact form sets.
struct StageName {
  const char *name, *bare;
};
constexpr StageName kStageNames[] = {
    {"edgeblur", "kernel"}, {"exposure", "mode"}, {"bloom", "method"}, {"tonemap", "curve"}, {"fxaa", "preset"}};

// One stage's JSON object, read field by field: each read marks the field used, and finish()
// refuses any field left unread.
class Fields {
public:
  Fields(const json &object, std::string where) : object_(object), where_(std::move(where)) {}
  const std::string &where() const { return where_; }
  float number(const char *key, float fallback, float low, float high) {
    used_.insert(key);
    if (!object_.contains(key)) return fallback;
    const json &v = object_.at(key);
    if (!v.is_number()) throw Error(where_, std::string("\"") + key + "\" must be a number");
    const double d = v.get<double>();
    if (!std::isfinite(d) || d < low || d > high) {
      std::ostringstream range;
      range << "[" << low << ", " << high << "]";
      throw Error(where_,
                  std::string("\"") + key + "\" must be a finite number within " + range.str() + ", not " + v.dump());
    }
    return float(d);
  }
  std::string word(const char *key, const std::string &fallback) {
    used_.insert(key);
    if (!object_.contains(key)) return fallback;
    if (!object_.at(key).is_string()) throw Error(where_, std::string("\"") + key + "\" must be a string");
    return object_.at(key).get<std::string>();
  }
  // Refuses `key` when given: it does not apply to this stage's `kind`.
  void refuse(const char *key, const std::string &kind) const {
    if (object_.contains(key)) throw Error(where_, std::string("\"") + key + "\" does not apply to " + kind);
  }
  void finish() const {
    for (const auto &[key, value] : object_.items())
      if (!used_.count(key) && key != "stage") throw Error(where_, "unknown parameter \"" + key + "\"");
  }

private:
  const json &object_;
  std::string where_;
  std::set<std::string> used_;
};

template <typename Enum, size_t N>
Enum named(const std::pair<const char *, Enum> (&names)[N], const std::string &text, const Fields &f, const char *key) {
  std::string known;
  for (const auto &[name, value] : names) {
    if (text == name) return value;
    known += std::string(known.empty() ? "" : ", ") + name;
  }
  throw Error(f.where(), std::string("\"") + key + "\" must be one of " + known + ", not \"" + text + "\"");
}

constexpr std::pair<const char *, ExposureMode> kExposureModes[] = {
    {"manual", ExposureMode::Manual}, {"ev100", ExposureMode::Ev100}, {"auto", ExposureMode::Auto}};
constexpr std::pair<const char *, BloomMethod> kBloomMethods[] = {{"gaussian", BloomMethod::Gaussian},
                                                                  {"pyramid", BloomMethod::Pyramid}};
constexpr std::pair<const char *, ToneCurve> kToneCurves[] = {{"reinhard", ToneCurve::Reinhard},
                                                              {"reinhard-extended", ToneCurve::ReinhardExtended},
                                                              {"pbr-neutral", ToneCurve::PbrNeutral},
                                                              {"aces-narkowicz", ToneCurve::AcesNarkowicz},
                                                              {"aces-hill", ToneCurve::AcesHill}};
constexpr std::pair<const char *, DisplayEncoding> kDisplays[] = {{"srgb", DisplayEncoding::Srgb},
                                                                  {"gamma2.2", DisplayEncoding::Gamma22}};
constexpr double kMaxDisplayCode = 255.0; // 8 bits

template <typename Enum, size_t N> const char *name_of(const std::pair<const char *, Enum> (&names)[N], Enum e) {
  for (const auto &[name, value] : names)
    if (value == e) return name;
  return "";
}

ExposureStage parse_exposure(Fields &f) {
  ExposureStage s;
  s.mode = named(kExposureModes, f.word("mode", "auto"), f, "mode");
  const char *mode = name_of(kExposureModes, s.mode);
  s.compensation = f.number("compensation", 0.0f, -64.0f, 64.0f);
  if (s.mode == ExposureMode::Ev100)
    s.ev100 = f.number("ev100", 0.0f, -64.0f, 64.0f);
  else
    f.refuse("ev100", std::string("mode ") + mode);
  if (s.mode == ExposureMode::Auto) {
    s.key = f.number("key", s.key, 1e-6f, 1e6f);
    s.delta = f.number("delta", s.delta, 1e-12f, 1.0f);
    s.low_percentile = f.number("low_percentile", 0.0f, 0.0f, 100.0f);
    s.high_percentile = f.number("high_percentile", 100.0f, 0.0f, 100.0f);
    if (s.low_percentile > s.high_percentile)
      throw Error(f.where(), "\"low_percentile\" must not exceed \"high_percentile\"");
  } else {
    for (const char *key : {"key", "delta", "low_percentile", "high_percentile"})
      f.refuse(key, std::string("mode ") + mode);
  }
  return s;
}

BloomStage parse_bloom(Fields &f) {
  BloomStage s;
  s.method = named(kBloomMethods, f.word("method", "pyramid"), f, "method");
  s.threshold = f.number("threshold", s.threshold, 0.0f, 1e30f);
  s.weight = f.number("weight", s.weight, 0.0f, 1e30f);
  if (s.method == BloomMethod::Gaussian) {
    s.sigma = f.number("sigma", s.sigma, 1e-3f, kMaxBloomSigma);
    f.refuse("levels", "method gaussian");
  } else {
    const float levels = f.number("levels", float(s.levels), 1.0f, float(kMaxBloomLevels));
    if (levels != std::floor(levels)) throw Error(f.where(), "\"levels\" must be a whole number");
    s.levels = int(levels);
    f.refuse("sigma", "method pyramid");
  }
  return s;
}

ToneMapStage parse_tone_map(Fields &f) {
  ToneMapStage s;
  s.curve = named(kToneCurves, f.word("curve", "pbr-neutral"), f, "curve");
  if (s.curve == ToneCurve::ReinhardExtended)
    s.white = f.number("white", 0.0f, 0.0f, 1e30f);
  else
    f.refuse("white", std::string("curve ") + name_of(kToneCurves, s.curve));
  return s;
}

EdgeBlurStage parse_edge_blur(Fields &f) {
  EdgeBlurStage s;
  s.normal_barrier = f.number("normal_barrier", s.normal_barrier, -1.0f, 1.0f);
  s.depth_barrier = f.number("depth_barrier", s.depth_barrier, 0.0f, 1e30f);
  s.kernel = f.number("kernel", s.kernel, 0.0f, 1.0f);
  return s;
}

FxaaStage parse_fxaa(Fields &f) {
  FxaaStage s;
  const float preset = f.number("preset", float(s.preset), 10.0f, 39.0f);
  s.preset = int(preset);
  if (preset != std::floor(preset) || fxaa_steps(s.preset).empty())
    throw Error(f.where(), "\"preset\" must be one of 10..15, 20..29, 39, not " + std::to_string(preset));
  s.subpix = f.number("subpix", s.subpix, 0.0f, 1.0f);
  s.edge_threshold = f.number("edge_threshold", s.edge_threshold, 0.0f, 1.0f);
  s.edge_threshold_min = f.number("edge_threshold_min", s.edge_threshold_min, 0.0f, 1.0f);
  return s;
}

// "a:b,c=1;d" as JSON: {"stages": [{"stage": "a", <bare key>: "b", "c": 1}, {"stage": "d"}]}.
json compact_to_json(const std::string &text, const std::string &source) {
  json j = {{"stages", json::array()}};
  std::stringstream stages(text);
  std::string stage;
  while (std::getline(stages, stage, ';')) {
    if (stage.empty()) continue;
    const size_t colon = stage.find(':');
    json object = {{"stage", stage.substr(0, colon)}};
    const char *bare = nullptr;
    for (const StageName &n : kStageNames)
      if (object["stage"] == n.name) bare = n.bare;
    if (colon != std::string::npos) {
      std::stringstream params(stage.substr(colon + 1));
      std::string param;
      while (std::getline(params, param, ',')) {
        const size_t eq = param.find('=');
        const std::string key = eq == std::string::npos ? (bare ? bare : "") : param.substr(0, eq);
        const std::string value = eq == std::string::npos ? param : param.substr(eq + 1);
        if (key.empty())
          throw Error(source,
                      "stage \"" + object["stage"].get<std::string>() + "\": \"" + param + "\" is not name=value");
        char *end = nullptr;
        const double number = std::strtod(value.c_str(), &end);
        if (!value.empty() && end == value.c_str() + value.size())
          object[key] = number;
        else
          object[key] = value;
      }
    }
    if (object["stage"] == "display") {
      j["display"] = object.value("mode", object.value("encoding", std::string()));
      continue;
    }
    j["stages"].push_back(object);
  }
  return j;
}

} // namespace

std::string post_stage_layer(const PostStage &stage) {
  static constexpr const char *kLayers[] = {"exposed", "bloom", "tonemapped", "aa", "edgeblur"};
  return kLayers[stage.index()];
}

PostChain parse_post_chain(const std::string &text, const std::string &source) {
  json j;
  const bool is_json =
      text.find_first_not_of(" \t\r\n") != std::string::npos && text[text.find_first_not_of(" \t\r\n")] == '{';
  if (is_json) {
    j = json::parse(text, nullptr, false);
    if (j.is_discarded()) throw Error(source, "is not valid JSON");
  } else {
    j = compact_to_json(text, source);
  }
  if (!j.is_object() || !j.contains("stages") || !j["stages"].is_array())
    throw Error(source, "needs \"stages\": a list of stages");
  for (const auto &[key, value] : j.items())
    if (key != "stages" && key != "display") throw Error(source, "unknown field \"" + key + "\"");
  PostChain chain;
  if (j.contains("display")) {
    const Fields top(j, source);
    if (!j["display"].is_string()) throw Error(source, "\"display\" must be a string");
    chain.display = named(kDisplays, j["display"].get<std::string>(), top, "display");
  }
  std::set<size_t> kinds;
  for (size_t i = 0; i < j["stages"].size(); ++i) {
    const json &object = j["stages"][i];
    const std::string where = source + ": stage " + std::to_string(i + 1);
    if (!object.is_object() || !object.contains("stage") || !object["stage"].is_string())
      throw Error(where, "needs \"stage\": exposure, bloom, tonemap, fxaa or edgeblur");
    const std::string name = object["stage"].get<std::string>();
    Fields f(object, where + " (" + name + ")");
    if (name == "exposure")
      chain.stages.emplace_back(parse_exposure(f));
    else if (name == "bloom")
      chain.stages.emplace_back(parse_bloom(f));
    else if (name == "tonemap")
      chain.stages.emplace_back(parse_tone_map(f));
    else if (name == "fxaa")
      chain.stages.emplace_back(parse_fxaa(f));
    else if (name == "edgeblur")
      chain.stages.emplace_back(parse_edge_blur(f));
    else
      throw Error(where, "unknown stage \"" + name + "\" (exposure, bloom, tonemap, fxaa, edgeblur)");
    f.finish();
    if (!kinds.insert(chain.stages.back().index()).second)
      throw Error(where + " (" + name + ")", "appears twice: each stage runs at most once");
  }
  if (chain.stages.empty()) throw Error(source, "has no stages");
  return chain;
}

std::string post_chain_json(const PostChain &chain) {
  json j = {{"display", name_of(kDisplays, chain.display)}, {"stages", json::array()}};
  for (const PostStage &stage : chain.stages) {
    json o;
    if (const auto *e = std::get_if<ExposureStage>(&stage)) {
      o = {{"stage", "exposure"}, {"mode", name_of(kExposureModes, e->mode)}, {"compensation", e->compensation}};
      if (e->mode == ExposureMode::Ev100) o["ev100"] = e->ev100;
      if (e->mode == ExposureMode::Auto) {
        o["key"] = e->key;
        o["delta"] = e->delta;
        o["low_percentile"] = e->low_percentile;
        o["high_percentile"] = e->high_percentile;
      }
    } else if (const auto *b = std::get_if<BloomStage>(&stage)) {
      o = {{"stage", "bloom"},
           {"method", name_of(kBloomMethods, b->method)},
           {"threshold", b->threshold},
           {"weight", b->weight}};
      if (b->method == BloomMethod::Gaussian)
        o["sigma"] = b->sigma;
      else
        o["levels"] = b->levels;
    } else if (const auto *t = std::get_if<ToneMapStage>(&stage)) {
      o = {{"stage", "tonemap"}, {"curve", name_of(kToneCurves, t->curve)}};
      if (t->curve == ToneCurve::ReinhardExtended) o["white"] = t->white;
    } else if (const auto *a = std::get_if<FxaaStage>(&stage)) {
      o = {{"stage", "fxaa"},
           {"preset", a->preset},
           {"subpix", a->subpix},
           {"edge_threshold", a->edge_threshold},
           {"edge_threshold_min", a->edge_threshold_min}};
    } else if (const auto *e = std::get_if<EdgeBlurStage>(&stage)) {
      o = {{"stage", "edgeblur"},
           {"normal_barrier", e->normal_barrier},
           {"depth_barrier", e->depth_barrier},
           {"kernel", e->kernel}};
    }
    j["stages"].push_back(o);
  }
  return j.dump();
}

PostResult apply_post_chain(const PostChain &chain, const RgbImage &input, const PostGBuffer *gbuffer) {
  PostResult result;
  result.stages.reserve(chain.stages.size());
  const RgbImage *current = &input;
  const size_t n = size_t(input.width) * size_t(input.height);
  const auto map_pixels = [&](RgbImage &out, auto pixel) {
    tbb::parallel_for(size_t(0), n, [&](size_t i) { out.set(i, pixel(current->at(i))); });
  };
  for (const PostStage &stage : chain.stages) {
    RgbImage out;
    out.width = input.width;
    out.height = input.height;
    if (const auto *a = std::get_if<FxaaStage>(&stage)) {
      out = fxaa(*a, *current);
    } else if (const auto *e = std::get_if<EdgeBlurStage>(&stage)) {
      if (!gbuffer || gbuffer->width != input.width || gbuffer->height != input.height)
        throw Error("post stage edgeblur", "needs the render's G-buffer (depth and normals): only with dsr render "
                                           "--post, not on an image alone");
      out = edge_blur(*e, *current, *gbuffer);
    } else if (const auto *b = std::get_if<BloomStage>(&stage)) {
      out = bloom_glow(*b, *current);
      const float weight = b->weight;
      tbb::parallel_for(size_t(0), n, [&](size_t i) { out.set(i, current->at(i) + weight * out.at(i)); });
    } else {
      for (Plane<float> &p : out.rgb)
        size_plane(p, n);
      if (const auto *e = std::get_if<ExposureStage>(&stage)) {
        const Exposure exposure = expose(*e, *current);
        result.measures.emplace_back("exposure.scale", exposure.scale);
        if (e->mode == ExposureMode::Auto) {
          result.measures.emplace_back("exposure.log_average_luminance", exposure.average.luminance);
          result.measures.emplace_back("exposure.pixels_averaged", double(exposure.average.pixels));
          result.measures.emplace_back("exposure.pixels_invalid", double(exposure.average.invalid));
        }
        const float scale = exposure.scale;
        map_pixels(out, [scale](glm::vec3 c) { return c * scale; });
      } else if (const auto *t = std::get_if<ToneMapStage>(&stage)) {
        float white = t->white;
        if (t->curve == ToneCurve::ReinhardExtended && white == 0.0f) {
          for (size_t i = 0; i < n; ++i) {
            const float l = luminance(current->at(i));
            if (std::isfinite(l)) white = std::max(white, l);
          }
          result.measures.emplace_back("tonemap.white", white);
        }
        const ToneCurve curve = t->curve;
        map_pixels(out, [curve, white](glm::vec3 c) { return tone_map(curve, c, white); });
      }
    }
    result.stages.emplace_back(post_stage_layer(stage), std::move(out));
    current = &result.stages.back().second;
  }
  // Row by row in parallel, each row's non-finite values counted apart: the same count for any
  // thread count.
  for (Plane<uint8_t> &p : result.display)
    size_plane(p, n);
  const size_t width = size_t(input.width);
  std::vector<size_t> row_non_finite(size_t(input.height), 0);
  tbb::parallel_for(size_t(0), size_t(input.height), [&](size_t y) {
    for (size_t c = 0; c < 3; ++c)
      for (size_t i = y * width; i < (y + 1) * width; ++i) {
        const double code = display_code(current->rgb[c][i], chain.display, kMaxDisplayCode);
        row_non_finite[y] += !std::isfinite(code);
        result.display[c][i] = std::isfinite(code) ? uint8_t(code) : 0;
      }
  });
  size_t non_finite = 0;
  for (size_t count : row_non_finite)
    non_finite += count;
  result.measures.emplace_back("display.non_finite_values", double(non_finite));
  return result;
}

} // namespace dsr
