#include "app/render_options.hpp"

#include "app/option_names.hpp"
#include "app/printable.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <sstream>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "dsr/ambient_occlusion.hpp"
#include "dsr/error.hpp"
#include "dsr/lights.hpp"
#include "dsr/output.hpp"
#include "dsr/sampling.hpp"
#include "dsr/shadow_maps.hpp"

namespace dsr::app {
namespace {

constexpr Named<GtaoQuality> kGtaoQualities[] = {
    {"low", {1, 2}}, {"medium", {2, 2}}, {"high", {3, 3}}, {"ultra", {9, 3}}};

glm::vec3 parse_vec3(const std::string &text, const char *option) {
  std::istringstream in(text);
  glm::vec3 v;
  char comma1 = 0, comma2 = 0;
  in >> v.x >> comma1 >> v.y >> comma2 >> v.z;
  if (!in || comma1 != ',' || comma2 != ',' || !(in >> std::ws).eof())
    throw Error(option, "'" + text + "' is not X,Y,Z");
  return v;
}

// G-buffer layer names, and the shading layers diffuse, specular, lights and layers; or all.
OutputLayers parse_aovs(const std::string &text) {
  OutputLayers out;
  if (text == "all") {
    out.gbuffer = LayerSet::all();
    out.split = true;
    out.fragments = true;
    return out;
  }
  std::istringstream in(text);
  std::string name;
  while (std::getline(in, name, ',')) {
    if (name == "diffuse" || name == "specular") {
      out.split = true;
    } else if (name == "lights") {
      out.lights = true;
    } else if (name == "visibility") {
      out.visibility = true;
    } else if (name == "layers") {
      out.fragments = true;
    } else if (auto layer = layer_from_name(name)) {
      out.gbuffer.insert(*layer);
    } else {
      throw Error("--aov", "'" + name +
                               "' is not a layer (Z, P, N, Ng, albedo, roughness, metallic, occlusion, "
                               "emission, uv, id, diffuse, specular, lights, visibility, layers, coverage, or all)");
    }
  }
  return out;
}

// The layers as --aov names them, in one order (the settings record).
std::string aov_names(const OutputLayers &layers) {
  std::string names = layers.gbuffer.to_string();
  for (const auto &[on, name] : {std::pair{layers.split, "diffuse,specular"}, std::pair{layers.lights, "lights"},
                                 std::pair{layers.fragments, "layers"}})
    if (on) names += (names.empty() ? "" : ",") + std::string(name);
  return names;
}

// exact, sorted-by-object or k-layers=N.
void parse_transparency(const std::string &text, RenderArgs &a) {
  a.k_layers = 0;
  if (text == "exact") {
    a.transparency = TransparencyMode::Exact;
  } else if (text == "sorted-by-object") {
    a.transparency = TransparencyMode::SortedByObject;
  } else if (text.rfind("k-layers=", 0) == 0) {
    a.transparency = TransparencyMode::KLayers;
    size_t used = 0;
    const std::string count = text.substr(9);
    try {
      a.k_layers = std::stoi(count, &used);
    } catch (const std::exception &) {
      used = 0;
    }
    if (used == 0 || used != count.size() || a.k_layers < 1)
      throw Error("--transparency", "'" + text + "': k-layers=N needs a whole number N >= 1");
  } else {
    throw Error("--transparency", "'" + text + "' is not exact, sorted-by-object or k-layers=N");
  }
}

// Comma-separated finite numbers, `min` to `max` of them; `option` and `form` name them in the error.
std::vector<float> parse_numbers(const std::string &text, size_t min, size_t max, const char *option,
                                 const char *form) {
  std::vector<float> values;
  bool numbers = true;
  std::istringstream in(text);
  for (std::string field; std::getline(in, field, ',');) {
    std::istringstream number(field);
    float v = 0.0f;
    numbers = numbers && (number >> v) && (number >> std::ws).eof() && std::isfinite(v);
    values.push_back(v);
  }
  if (!numbers || values.size() < min || values.size() > max)
    throw Error(option, "'" + text + "' is not " + form + " (finite numbers)");
  return values;
}

// CONSTANT,SLOPE or CONSTANT,SLOPE,CLAMP: Direct3D's DepthBias, SlopeScaledDepthBias, DepthBiasClamp.
DepthBias parse_depth_bias(const std::string &text) {
  const std::vector<float> v = parse_numbers(text, 2, 3, "--shadow-bias", "CONSTANT,SLOPE or CONSTANT,SLOPE,CLAMP");
  return {v[0], v[1], v.size() == 3 ? v[2] : 0.0f};
}

// The moment filters as --shadow-filter names them.
constexpr Named<ShadowFilter> kMomentFilters[] = {{"vsm", ShadowFilter::Vsm},
                                                  {"evsm2", ShadowFilter::Evsm2},
                                                  {"evsm4", ShadowFilter::Evsm4},
                                                  {"msm", ShadowFilter::Msm}};

// hard, bilinear, pcfN (N odd, 3..15), optimizedN, poisson16[-rotated], or a moment filter.
void parse_shadow_filter(const std::string &text, ShadowMapSettings &s) {
  const auto moment = std::find_if(std::begin(kMomentFilters), std::end(kMomentFilters),
                                   [&](const Named<ShadowFilter> &n) { return text == n.name; });
  if (moment != std::end(kMomentFilters)) {
    s.filter = moment->value;
  } else if (text == "hard") {
    s.filter = ShadowFilter::Hard;
  } else if (text == "bilinear") {
    s.filter = ShadowFilter::Bilinear;
  } else if (text == "poisson16" || text == "poisson16-rotated" || text == "poisson64" || text == "poisson64-rotated") {
    s.filter = ShadowFilter::Poisson;
    s.poisson_taps = text.rfind("poisson64", 0) == 0 ? 64 : 16;
    s.rotate_per_pixel = text.size() > 9;
  } else {
    const bool optimized = text.rfind("optimized", 0) == 0;
    const size_t digits = optimized ? 9 : 3;
    int n = 0;
    size_t used = 0;
    if ((optimized || text.rfind("pcf", 0) == 0) && text.size() > digits &&
        std::isdigit(static_cast<unsigned char>(text[digits]))) {
      n = std::stoi(text.substr(digits), &used);
      used += digits;
    }
    const bool size_ok = optimized ? n == 3 || n == 5 || n == 7 : n >= 3 && n <= 15 && n % 2 == 1;
    if (used != text.size() || !size_ok)
      throw Error("--shadow-filter", "'" + text +
                                         "' is not hard, bilinear, pcfN (N odd, 3..15), optimizedN (N 3, 5 or 7), "
                                         "poisson16|64[-rotated], vsm, evsm2, evsm4 or msm");
    s.filter = optimized ? ShadowFilter::Optimized : ShadowFilter::Pcf;
    s.pcf_size = n;
  }
}

std::string shadow_filter_name(const ShadowMapSettings &s) {
  switch (s.filter) {
  case ShadowFilter::Hard: return "hard";
  case ShadowFilter::Bilinear: return "bilinear";
  case ShadowFilter::Pcf: return "pcf" + std::to_string(s.pcf_size);
  case ShadowFilter::Optimized: return "optimized" + std::to_string(s.pcf_size);
  case ShadowFilter::Poisson:
    return "poisson" + std::to_string(s.poisson_taps) + (s.rotate_per_pixel ? "-rotated" : "");
  case ShadowFilter::Vsm:
  case ShadowFilter::Evsm2:
  case ShadowFilter::Evsm4:
  case ShadowFilter::Msm: return name_of(kMomentFilters, s.filter);
  }
  return "?";
}

// Adds a shadow-map option to `cmd`: `set` applies its value to *args, and the option is noted as
// given (they need --shadows shadowmap: to_settings says so).
template <typename T, typename Set>
CLI::Option *add_shadow_map_option(CLI::App *cmd, RenderArgs *args, const char *option, Set set,
                                   const std::string &help) {
  return cmd->add_option_function<T>(
      option,
      [args, option, set](const T &value) {
        set(*args, value);
        args->shadow_map_option = option;
      },
      help);
}

// A shadow-map flag: sets *member and, like the options above, is noted as a shadow-map option.
void add_shadow_map_flag(CLI::App *cmd, RenderArgs *args, const char *flag, bool ShadowMapSettings::*member,
                         const std::string &help) {
  cmd->add_flag_function(
      flag,
      [args, flag, member](std::int64_t) {
        args->shadow_map.*member = true;
        args->shadow_map_option = flag;
      },
      help);
}

// Adds `option`, an X,Y,Z vector parsed into *value, to `cmd`.
template <typename Vec3>
CLI::Option *add_vec3_option(CLI::App *cmd, const char *option, Vec3 *value, const std::string &help) {
  return cmd
      ->add_option_function<std::string>(
          option, [value, option](const std::string &text) { *value = parse_vec3(text, option); }, help)
      ->type_name("X,Y,Z");
}

// The moment-map options need a filter that reads them, and EVSM's exponents must fit the format.
void check_moment_options(const RenderArgs &a) {
  const ShadowFilter f = a.shadow_map.filter;
  const std::string filter = "not with --shadow-filter " + shadow_filter_name(a.shadow_map);
  if (!a.moment_option.empty() && !is_moment_filter(f))
    throw Error(a.moment_option, "sets up a moment map: it needs --shadow-filter vsm, evsm2, evsm4 or msm, " + filter);
  if (a.shadow_map.receiver_plane_bias && is_moment_filter(f))
    throw Error("--shadow-receiver-plane", "applies to the comparison filters (hard, bilinear, pcf, optimized, "
                                           "poisson), " +
                                               filter);
  const bool evsm = f == ShadowFilter::Evsm2 || f == ShadowFilter::Evsm4;
  if (a.shadow_map.moments.evsm_exponents && !evsm)
    throw Error("--shadow-evsm-exponents", "needs --shadow-filter evsm2 or evsm4, " + filter);
  if (a.msm_bias_given && f != ShadowFilter::Msm)
    throw Error("--shadow-msm-bias", "needs --shadow-filter msm, " + filter);
  const glm::vec2 c = evsm_exponents(a.shadow_map.moments);
  const float limit = evsm_exponent_limit(a.shadow_map.moments.format);
  if (evsm && (c.x > limit || c.y > limit))
    throw Error("--shadow-evsm-exponents",
                std::string("must be at most ") +
                    (a.shadow_map.moments.format == MomentFormat::Float16 ? "5.54 with --shadow-moment-format fp16"
                                                                          : "42 with --shadow-moment-format fp32") +
                    " (the squared warp must fit the format)");
}

} // namespace

ParsedRender to_settings(const RenderArgs &a) {
  ParsedRender parsed;
  RenderSettings &s = parsed.settings;
  s.width = a.width;
  s.height = a.height;
  s.threads = a.threads;
  s.aovs = a.aov.gbuffer;
  if (is_lossy(a.compression) && !(a.aov.gbuffer == LayerSet{})) // refused before rendering, not after
    throw Error("--compression", std::string(name_of(kExrCompressions, a.compression)) +
                                     " is lossy: not with the G-buffer layers of --aov (" + a.aov.gbuffer.to_string() +
                                     "; a reference's layers are compared exactly)");
  if (a.zip_level && a.compression != ExrCompression::Zip && a.compression != ExrCompression::Zips)
    throw Error("--zip-level", "is the deflate level: only with --compression zip or zips, not " +
                                   std::string(name_of(kExrCompressions, a.compression)));
  s.lighting.split_layers = a.aov.split;
  s.lighting.lights_layer = a.aov.lights;
  s.lighting.visibility_layer = a.aov.visibility;
  if (a.aov.visibility && a.shadows == ShadowMethod::None)
    throw Error("--aov", "visibility needs shadowed lights: not with --shadows none");
  s.transparency.layers_layer = a.aov.fragments;
  s.half = a.half;
  s.raster_tile = a.raster_tile;
  s.lighting.tile = a.light_tile;
  s.lighting.ambient = a.ambient;
  s.lighting.ao = a.ao;
  // An AO option the chosen method does not read is refused, not ignored.
  const AoMethod ao_method = a.ao.method;
  const char *ao_name = name_of(kAoMethods, ao_method);
  if (a.ao_samples && ao_method != AoMethod::RayTraced && !a.ao.measure_error)
    throw Error("--ao-samples",
                std::string("counts rays: only with --ao raytraced or --ao-error, not --ao ") + ao_name);
  if (a.ao_radius && ao_method == AoMethod::None) throw Error("--ao-radius", "needs an --ao method");
  if (a.ao_radius && ao_method == AoMethod::Ssao && !a.ao.measure_error)
    throw Error("--ao-radius", "is not read by --ao ssao (its kernel is in texture coordinates: --ssao-offset-scale); "
                               "with --ao-error it is the reference rays' reach");
  if (a.ao_normal && ao_method != AoMethod::RayTraced && ao_method != AoMethod::Gtao)
    throw Error("--ao-normal",
                std::string("needs --ao raytraced or gtao, not --ao ") + ao_name +
                    (ao_method == AoMethod::Hbao || ao_method == AoMethod::Hbao2008 || ao_method == AoMethod::Ssao
                         ? " (it reads depth only)"
                         : ""));
  if ((a.hbao_2008_directions || a.hbao_2008_steps || a.hbao_2008_angle_bias) && ao_method != AoMethod::Hbao2008)
    throw Error(a.hbao_2008_directions ? "--hbao-2008-directions"
                : a.hbao_2008_steps    ? "--hbao-2008-steps"
                                       : "--hbao-2008-angle-bias",
                std::string("is a setting of --ao hbao-2008, not of --ao ") + ao_name);
  if (a.hbao_2008_directions) s.lighting.ao.hbao_2008.directions = *a.hbao_2008_directions;
  if (a.hbao_2008_steps) s.lighting.ao.hbao_2008.steps = *a.hbao_2008_steps;
  if (a.hbao_2008_angle_bias) s.lighting.ao.hbao_2008.angle_bias_degrees = *a.hbao_2008_angle_bias;
  if ((a.ssao_samples || a.ssao_offset_scale) && ao_method != AoMethod::Ssao)
    throw Error(a.ssao_samples ? "--ssao-samples" : "--ssao-offset-scale",
                std::string("is a setting of --ao ssao, not of --ao ") + ao_name);
  if (a.ssao_samples && *a.ssao_samples % 8 != 0)
    throw Error("--ssao-samples", "must be a multiple of 8 (each ring is a cube's 8 corners)");
  if (a.ssao_samples) s.lighting.ao.ssao.samples = *a.ssao_samples;
  if (a.ssao_offset_scale) s.lighting.ao.ssao.offset_scale = *a.ssao_offset_scale;
  if (a.ao.blur.method != AoBlur::None && !takes_ao_blur(ao_method))
    throw Error("--ao-blur", std::string("blurs --ao ssao, hbao or hbao-2008, not --ao ") + ao_name +
                                 (ao_method == AoMethod::Gtao ? " (it has its own denoiser: --gtao-denoise)" : ""));
  if ((a.ao_blur_radius || a.ao_blur_sharpness) && a.ao.blur.method == AoBlur::None)
    throw Error(a.ao_blur_radius ? "--ao-blur-radius" : "--ao-blur-sharpness", "is a setting of --ao-blur bilateral");
  if (a.ao_blur_radius) s.lighting.ao.blur.radius = *a.ao_blur_radius;
  if (a.ao_blur_sharpness) s.lighting.ao.blur.sharpness = *a.ao_blur_sharpness;
  if (a.ao.multibounce && ao_method == AoMethod::None) throw Error("--ao-multibounce", "needs an --ao method");
  if (a.ao.resolution == AoResolution::Half && !is_screen_space(ao_method))
    throw Error("--ao-resolution", std::string("half is for the screen-space methods, not --ao ") + ao_name);
  if (a.ao_samples) s.lighting.ao.samples = *a.ao_samples;
  if (a.ao_radius) s.lighting.ao.radius = *a.ao_radius;
  if (a.ao_normal) s.lighting.ao.normal = *a.ao_normal;
  if ((a.gtao_quality || a.gtao_denoise) && ao_method != AoMethod::Gtao)
    throw Error(a.gtao_quality ? "--gtao-quality" : "--gtao-denoise",
                std::string("is a setting of --ao gtao, not of --ao ") + ao_name);
  if (a.gtao_quality) {
    s.lighting.ao.gtao.slices = a.gtao_quality->slices;
    s.lighting.ao.gtao.steps = a.gtao_quality->steps;
  }
  if (a.gtao_denoise) s.lighting.ao.gtao.denoise_passes = *a.gtao_denoise;
  if (a.ao.measure_error && !is_screen_space(ao_method))
    throw Error("--ao-error", "measures a screen-space technique against the rays: only with --ao gtao, hbao or ssao");
  s.lighting.mix = a.brdf;
  s.lighting.tiled_culling = a.tiled_culling;
  s.lighting.shadows = a.shadows;
  s.lighting.shadow_map = a.shadow_map;
  s.lighting.shadow_map_error = a.shadow_error;
  if (a.shadow_error && a.shadows != ShadowMethod::ShadowMap)
    throw Error("--shadow-error", "measures shadow maps: it needs --shadows shadowmap");
  if (!a.shadow_map_option.empty() && a.shadows != ShadowMethod::ShadowMap)
    throw Error(a.shadow_map_option, "sets up shadow maps: it needs --shadows shadowmap");
  check_moment_options(a);
  s.lighting.light_threshold = a.light_threshold;
  s.lighting.min_roughness = a.min_roughness;
  s.anisotropy = a.anisotropy;
  if (!a.lights_file.empty()) parsed.lights = read_lights_file(a.lights_file, a.max_memory_mib << 20);
  s.lights_mode = a.lights_mode;
  s.camera.gltf_camera = a.camera;
  s.camera.eye = a.eye;
  s.camera.target = a.target;
  if (s.camera.eye.has_value() != s.camera.target.has_value()) throw Error("--eye/--target", "give both or neither");
  if (s.camera.gltf_camera && s.camera.eye) throw Error("--camera", "cannot be combined with --eye/--target");
  s.camera.up = a.up;
  s.camera.yfov_degrees = a.fov;
  s.camera.znear = a.znear;
  s.camera.zfar = a.zfar;
  s.camera.reversed_z = a.reversed_z;
  if (!a.setup_file.empty()) { // the harness's camera and lights (its lights replace the scene's)
    if (s.camera.gltf_camera || s.camera.eye) throw Error("--setup", "gives the camera: not with --camera or --eye");
    if (!a.lights_file.empty()) throw Error("--setup", "gives the lights: not with --lights");
    HarnessSetup setup = read_setup_file(a.setup_file, a.max_memory_mib << 20);
    setup.camera.reversed_z = a.reversed_z;
    s.camera = setup.camera;
    parsed.lights = std::move(setup.lights);
    s.lights_mode = LightsMode::Replace;
    if (!a.size_given) {
      s.width = setup.width.value_or(s.width);
      s.height = setup.height.value_or(s.height);
    }
  }
  if (!a.camera_json.empty()) { // replaces a setup file's camera, keeps its lights
    if (s.camera.gltf_camera || (a.setup_file.empty() && s.camera.eye))
      throw Error("--camera-json", "gives the camera: not with --camera or --eye");
    s.camera = read_camera_json(a.camera_json, "--camera-json");
    s.camera.reversed_z = a.reversed_z;
  }
  s.spp = a.spp;
  sample_pattern(s.spp); // rejects an unsupported count here, naming the option
  s.filter = a.filter;
  s.transparency.mode = a.transparency;
  if (a.transparency == TransparencyMode::KLayers) s.transparency.k_layers = a.k_layers;
  s.transparency.shadows = a.transparent_shadows;
  s.transparency.max_fragment_bytes = a.fragment_memory_mib << 20;
  s.max_memory = a.max_memory_mib << 20;
  s.lighting.precision = a.precision;
  s.gbuffer_format = {a.gbuffer_normals, a.gbuffer_position};
  if (a.ground_truth) { // the command line refuses it with any of these (add_sampling_options)
    s.spp = 64;
    s.filter = PixelFilter::Box;
    s.lighting.precision = ShadingPrecision::Double;
    s.lighting.light_threshold = 0.0f;
    s.lighting.shadows = ShadowMethod::RayTraced;
  }
  return parsed;
}

std::string transparency_name(const RenderArgs &a) {
  switch (a.transparency) {
  case TransparencyMode::Exact: return "exact";
  case TransparencyMode::SortedByObject: return "sorted-by-object";
  case TransparencyMode::KLayers: return "k-layers=" + std::to_string(a.k_layers);
  }
  return "?";
}

void report_ignored_extensions(const Scene &scene, std::ostream &log) {
  for (const std::string &ext : ignored_extensions(scene))
    log << "dsr: " << printable(scene.file) << ": ignores extension " << printable(ext)
        << " (in extensionsUsed; rendered as if absent)\n";
}

LoadOptions load_options(const RenderArgs &a) {
  LoadOptions load;
  load.scene = a.scene;
  load.limits.max_memory = a.max_memory_mib << 20;
  load.limits.max_expansion = a.max_expansion;
  load.features = a.features;
  if (!a.asset_root.empty()) load.asset_root = a.asset_root;
  load.allow_outside_files = a.allow_outside_files;
  return load;
}

std::string settings_json(const RenderArgs &a, const RenderSettings &s) {
  nlohmann::ordered_json j;
  j["width"] = s.width;
  j["height"] = s.height;
  if (a.scene) j["scene"] = *a.scene;
  if (a.camera) j["camera"] = *a.camera;
  const auto array = [](glm::vec3 v) { return nlohmann::json::array({v.x, v.y, v.z}); };
  if (a.eye) {
    j["eye"] = array(*a.eye);
    j["target"] = array(a.target.value_or(glm::vec3(0.0f)));
    j["up"] = array(a.up);
    j["fov"] = a.fov;
  }
  if (a.znear) j["near"] = *a.znear;
  if (a.zfar) j["far"] = *a.zfar;
  j["reversed_z"] = a.reversed_z;
  j["aov"] = aov_names(a.aov);
  j["half"] = s.half;
  j["compression"] = name_of(kExrCompressions, a.compression);
  if (a.compression == ExrCompression::Zip || a.compression == ExrCompression::Zips)
    j["zip_level"] = a.zip_level.value_or(kDefaultZipLevel);
  j["raster_tile"] = s.raster_tile;
  j["tile_size"] = s.lighting.tile;
  j["brdf"] = name_of(kMaterialMixes, a.brdf);
  j["culling"] = name_of(kCullingModes, a.tiled_culling);
  j["shadows"] = name_of(kShadowModes, a.shadows);
  if (a.shadows == ShadowMethod::ShadowMap)
    j["shadow_map"] = {{"size", a.shadow_map.size},
                       {"point_shadows", name_of(kPointShadowLayouts, a.shadow_map.point_layout)},
                       {"cascades", a.shadow_map.cascades},
                       {"cascade_lambda", a.shadow_map.cascade_lambda},
                       {"stabilize_cascades", a.shadow_map.stabilize_cascades},
                       {"depth_format", name_of(kDepthFormats, a.shadow_map.format)},
                       {"bias", {a.shadow_map.bias.constant, a.shadow_map.bias.slope_scaled, a.shadow_map.bias.clamp}},
                       {"normal_offset", a.shadow_map.normal_offset},
                       {"receiver_plane_bias", a.shadow_map.receiver_plane_bias},
                       {"filter", shadow_filter_name(a.shadow_map)},
                       {"filter_radius", a.shadow_map.filter_radius},
                       {"error", a.shadow_error}};
  if (a.shadows == ShadowMethod::ShadowMap && is_moment_filter(a.shadow_map.filter)) {
    const MomentSettings &m = a.shadow_map.moments;
    const glm::vec2 c = evsm_exponents(m);
    j["shadow_map"]["moments"] = {{"format", name_of(kMomentFormats, m.format)},
                                  {"prefilter_sigma", m.prefilter_sigma},
                                  {"min_depth_deviation", m.min_depth_deviation},
                                  {"light_bleeding_reduction", m.light_bleeding_reduction},
                                  {"evsm_exponents", {c.x, c.y}},
                                  {"msm_bias", {m.msm_moment_bias, m.msm_depth_bias}}};
  }
  j["light_threshold"] = s.lighting.light_threshold;
  j["min_roughness"] = s.lighting.min_roughness;
  j["anisotropy"] = s.anisotropy;
  j["normal_maps"] = a.features.normal_maps;
  j["occlusion_maps"] = a.features.occlusion_maps;
  j["emission"] = a.features.emission;
  j["blend"] = a.features.blend;
  j["precision"] = name_of(kPrecisions, s.lighting.precision);
  j["ground_truth"] = a.ground_truth;
  j["gbuffer_normals"] = name_of(kNormalEncodings, a.gbuffer_normals);
  j["gbuffer_position"] = name_of(kPositionSources, a.gbuffer_position);
  j["ambient"] = array(a.ambient);
  j["ao"] = name_of(kAoMethods, a.ao.method);
  if (a.ao.method == AoMethod::RayTraced)
    j["ao_settings"] = {{"radius", s.lighting.ao.radius},
                        {"samples", s.lighting.ao.samples},
                        {"normal", name_of(kAoNormals, s.lighting.ao.normal)}};
  if (a.ao.method == AoMethod::Hbao)
    j["ao_settings"] = {{"radius", s.lighting.ao.radius},
                        {"bias", s.lighting.ao.hbao.bias},
                        {"intensity", s.lighting.ao.hbao.intensity},
                        {"measure_error", a.ao.measure_error}};
  if (a.ao.method == AoMethod::Gtao) {
    const GtaoSettings &g = s.lighting.ao.gtao;
    j["ao_settings"] = {{"radius", s.lighting.ao.radius},
                        {"normal", name_of(kAoNormals, s.lighting.ao.normal)},
                        {"slices", g.slices},
                        {"steps", g.steps},
                        {"radius_multiplier", g.radius_multiplier},
                        {"falloff_range", g.falloff_range},
                        {"sample_distribution_power", g.sample_distribution_power},
                        {"final_value_power", g.final_value_power},
                        {"depth_mip_sampling_offset", g.depth_mip_sampling_offset},
                        {"denoise_passes", g.denoise_passes},
                        {"measure_error", a.ao.measure_error}};
  }
  if (a.ao.method == AoMethod::Hbao2008) {
    const Hbao2008Settings &h = s.lighting.ao.hbao_2008;
    j["ao_settings"] = {{"radius", s.lighting.ao.radius},
                        {"directions", h.directions},
                        {"steps", h.steps},
                        {"angle_bias_degrees", h.angle_bias_degrees},
                        {"attenuation", h.attenuation},
                        {"contrast", h.contrast},
                        {"measure_error", a.ao.measure_error}};
  }
  if (a.ao.method == AoMethod::Ssao)
    j["ao_settings"] = {{"samples", s.lighting.ao.ssao.samples},
                        {"offset_scale", s.lighting.ao.ssao.offset_scale},
                        {"measure_error", a.ao.measure_error}};
  if (a.ao.blur.method != AoBlur::None)
    j["ao_settings"]["blur"] = {{"method", name_of(kAoBlurs, a.ao.blur.method)},
                                {"radius", s.lighting.ao.blur.radius},
                                {"sharpness", s.lighting.ao.blur.sharpness}};
  if (a.ao.multibounce) j["ao_settings"]["multibounce"] = true;
  if (a.ao.resolution == AoResolution::Half) j["ao_settings"]["resolution"] = "half";
  if (a.ao.measure_error) {
    j["ao_settings"]["error_samples"] = s.lighting.ao.samples;
    j["ao_settings"]["error_radius"] = s.lighting.ao.radius;
  }
  j["spp"] = s.spp;
  j["filter"] = name_of(kPixelFilters, s.filter);
  j["transparency"] = transparency_name(a);
  j["transparent_shadows"] = name_of(kTransparentShadows, a.transparent_shadows);
  if (!a.lights_file.empty()) {
    j["lights"] = a.lights_file;
    j["lights_mode"] = name_of(kLightsModes, a.lights_mode);
  }
  if (!a.setup_file.empty()) j["setup"] = a.setup_file;
  if (!a.asset_root.empty()) j["asset_root"] = a.asset_root;
  if (a.allow_outside_files) j["allow_outside_files"] = true;
  if (!a.camera_json.empty()) j["camera_json"] = a.camera_json;
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

void add_view_options(CLI::App *cmd, RenderArgs *args) {
  cmd->add_option("scene", args->scene_file, "glTF file (.gltf or .glb)")->required();
  cmd->add_option("--width", args->width, "image width in pixels (default 1280, or the setup file's)")
      ->check(CLI::Range(1, 16384))
      ->each([args](const std::string &) { args->size_given = true; });
  cmd->add_option("--height", args->height, "image height in pixels (default 720, or the setup file's)")
      ->check(CLI::Range(1, 16384))
      ->each([args](const std::string &) { args->size_given = true; });
  cmd->add_option("--asset-root", args->asset_root,
                  "buffer and image URIs may resolve inside this folder (default: the glTF file's own)");
  cmd->add_flag("--allow-outside-files", args->allow_outside_files,
                "let buffer and image URIs name files anywhere (absolute paths, ../, symlinks out)");
  cmd->add_option("--camera-json", args->camera_json,
                  "a camera object as in a setup file, as JSON text: {position, target, up, yfov_deg, near, far} or "
                  "{view, projection, clip} (what a batch manifest's camera entries become)");
  cmd->add_option("--setup", args->setup_file,
                  "a GPU test harness's camera and lights, one JSON file: {width, height, camera: {position, target, "
                  "up, yfov_deg, near, far}, lights: [...]} (its lights replace the scene's)");
  cmd->add_option("--scene", args->scene, "glTF scene index (default: the file's default scene)");
  cmd->add_option("--camera", args->camera, "glTF camera, by index or by camera or node name");
  add_vec3_option(cmd, "--eye", &args->eye, "camera position X,Y,Z (with --target)");
  add_vec3_option(cmd, "--target", &args->target, "point the camera looks at X,Y,Z");
  add_vec3_option(cmd, "--up", &args->up, "camera up vector X,Y,Z (default 0,1,0)");
  cmd->add_option("--fov", args->fov, "vertical field of view in degrees (default 45)");
  cmd->add_option("--near", args->znear, "near plane distance (default: fitted to the scene)");
  cmd->add_option("--far", args->zfar, "far plane distance (default: fitted to the scene; 'inf' for infinite)");
  cmd->add_flag("--reversed-z", args->reversed_z, "depth 1 at the near plane, test GREATER");
  cmd->add_option("--threads", args->threads, "worker threads (default: all)")->check(CLI::Range(0, 1024));
  cmd->add_option("--raster-tile", args->raster_tile, "rasterizer bin tile in pixels (default 32)")
      ->check(CLI::Range(4, 256));
  cmd->add_option("--max-memory", args->max_memory_mib,
                  "MiB that loading the scene, and the image planes and triangles of a render, may use (default 8192)")
      ->check(CLI::Range(uint64_t(1), uint64_t(1) << 30));
  cmd->add_option("--max-expansion", args->max_expansion,
                  "bytes the scene may decode to per byte of its files, plus 64 MiB (default 1024)")
      ->check(CLI::Range(uint64_t(1), uint64_t(1) << 40));
}

void add_output_options(CLI::App *cmd, RenderArgs *args) {
  cmd->add_option("-o,--output", args->output, "output EXR file")->required();
  cmd->add_option_function<std::string>(
      "--aov", [args](const std::string &text) { args->aov = parse_aovs(text); },
      "G-buffer layers to write: all, or a list such as Z,N,albedo,id");
  cmd->add_flag("--half", args->half, "write the beauty as half floats");
  add_named_option(cmd, "--compression", &args->compression, kExrCompressions,
                   "EXR compression: none, rle, zips, zip, piz; lossy, for a beauty without G-buffer layers: pxr24, "
                   "b44, dwaa (default zip)");
  cmd->add_option("--zip-level", args->zip_level,
                  "deflate level of zip and zips, 1 (fastest) to 9 (smallest); default 2")
      ->check(CLI::Range(1, 9));
  cmd->add_option("--stats", args->stats_file, "write timings and counters as JSON");
  cmd->add_option("--png", args->png_file,
                  "write an sRGB PNG preview of the beauty (with --post: the chain's display image)");
  add_post_options(cmd, args->post, "--post");
  cmd->add_flag("--quiet", args->quiet, "no progress bar (shown on a terminal for renders over 2 s)");
}

void add_sampling_options(CLI::App *cmd, RenderArgs *args) {
  cmd->add_option("--spp", args->spp,
                  "samples per pixel: 1 (pixel centre), 2, 4, 8, 16 (Direct3D patterns), 64, 256, 1024 (stratified)");
  add_named_option(cmd, "--filter", &args->filter, kPixelFilters,
                   "pixel filter for spp > 1: box, gaussian, blackman-harris (default box)");
  cmd->add_option_function<std::string>(
      "--transparency", [args](const std::string &text) { parse_transparency(text, *args); },
      "alpha BLEND compositing: exact (every fragment, depth order), sorted-by-object, or k-layers=N "
      "(the N nearest fragments) (default exact)");
  add_named_option(cmd, "--transparent-shadows", &args->transparent_shadows, kTransparentShadows,
                   "what BLEND surfaces do to shadow rays: opaque (cast none) or transmittance (default opaque)");
  cmd->add_option("--fragment-memory", args->fragment_memory_mib,
                  "MiB for the transparent fragment lists of one sample pass (default 4096)")
      ->check(CLI::Range(uint64_t(1), uint64_t(1) << 24));
  // --ground-truth sets these itself (add_lighting_options adds it, before this).
  if (CLI::Option *truth = cmd->get_option_no_throw("--ground-truth"))
    for (const char *name : {"--spp", "--filter", "--precision", "--light-threshold", "--shadows"})
      truth->excludes(cmd->get_option(name));
}

void add_lights_options(CLI::App *cmd, RenderArgs *args) {
  cmd->add_option("--lights", args->lights_file, "lights JSON file {\"lights\": [...]}, world space");
  add_named_option(cmd, "--lights-mode", &args->lights_mode, kLightsModes,
                   "add to the scene's lights or replace them (default add)");
}

void add_lighting_options(CLI::App *cmd, RenderArgs *args) {
  cmd->add_option("--tile-size", args->light_tile, "light culling tile in pixels (default 16)")
      ->check(CLI::Range(1, 256));
  add_lights_options(cmd, args);
  add_vec3_option(cmd, "--ambient", &args->ambient, "uniform ambient radiance R,G,B, times occlusion (default 0,0,0)");
  add_named_option(cmd, "--ao", &args->ao.method, kAoMethods,
                   "ambient occlusion of the ambient term, kept as the `ao` layer: raytraced (Embree rays, "
                   "cosine-distributed), gtao (Intel's XeGTAO over depth and normals), hbao (NVIDIA gl_ssao's "
                   "classic HBAO over depth), hbao-2008 (Bavoil and Sainz's HBAO, NVIDIA's DirectX 10 SDK shader, "
                   "with its tangent-angle bias), ssao (Crytek's SSAO over depth) or none (default none)");
  cmd->add_option("--ao-radius", args->ao_radius,
                  "world-space radius of ambient occlusion: the rays' reach, GTAO's (times 1.457) and the HBAOs' R "
                  "(default 1)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--ao-samples", args->ao_samples, "ambient-occlusion rays a sample, 1..4096 (default 16)")
      ->check(CLI::Range(1, 4096));
  cmd->add_option_function<std::string>(
         "--ao-normal",
         [args](const std::string &text) { args->ao_normal = parse_named(kAoNormals, text, "--ao-normal"); },
         "the hemisphere's normal: shading (N) or geometric (Ng) (default shading)")
      ->check(CLI::IsMember({"shading", "geometric"}));
  cmd->add_option_function<std::string>(
         "--gtao-quality",
         [args](const std::string &text) { args->gtao_quality = parse_named(kGtaoQualities, text, "--gtao-quality"); },
         "XeGTAO's preset, slices x steps: low 1x2, medium 2x2, high 3x3, ultra 9x3 (default high)")
      ->check(CLI::IsMember({"low", "medium", "high", "ultra"}));
  cmd->add_flag("--ao-error", args->ao.measure_error,
                "with a screen-space --ao: also trace --ao-samples rays a pixel and record its error against them "
                "(ao_error.* in --stats: RMSE, PSNR, and RMSE within 4 pixels of a depth discontinuity)");
  cmd->add_option("--hbao-2008-directions", args->hbao_2008_directions, "HBAO 2008's directions, 1 to 32 (default 16)")
      ->check(CLI::Range(1, kMaxHbao2008Directions));
  cmd->add_option("--hbao-2008-steps", args->hbao_2008_steps, "HBAO 2008's steps a direction, 1 to 64 (default 8)")
      ->check(CLI::Range(1, kMaxHbao2008Steps));
  cmd->add_option("--hbao-2008-angle-bias", args->hbao_2008_angle_bias,
                  "HBAO 2008's tangent-angle bias in degrees, [0, 90) (default 30)")
      ->check(CLI::Range(0.0f, 89.99f));
  cmd->add_option("--ssao-samples", args->ssao_samples,
                  "Crytek SSAO's samples, cube corners 8 a ring: 8 to 256 in steps of 8 (default 16)")
      ->check(CLI::Range(8, kMaxSsaoSamples));
  cmd->add_option("--ssao-offset-scale", args->ssao_offset_scale,
                  "Crytek SSAO's kernel in texture coordinates: its rings grow from this times 1 + 2.4 / samples "
                  "(default 0.01)")
      ->check(CLI::PositiveNumber);
  add_named_option(cmd, "--ao-blur", &args->ao.blur.method, kAoBlurs,
                   "blur of --ao ssao, hbao or hbao-2008 before shading: bilateral (gl_ssao's cross-bilateral blur, "
                   "depth-aware) or none (default none)");
  cmd->add_option("--ao-blur-radius", args->ao_blur_radius,
                  "the bilateral blur's taps either side, 1 to 16 (default 3)")
      ->check(CLI::Range(1, kMaxAoBlurRadius));
  cmd->add_option("--ao-blur-sharpness", args->ao_blur_sharpness,
                  "the bilateral blur's weight of view-depth differences, per world unit (default 40)")
      ->check(CLI::NonNegativeNumber);
  add_named_option(cmd, "--ao-resolution", &args->ao.resolution, kAoResolutions,
                   "where a screen-space --ao runs: full, or half (the top-left pixel of each 2x2, then a "
                   "nearest-depth upsampling) (default full)");
  cmd->add_flag("--ao-multibounce", args->ao.multibounce,
                "brighten the ambient term's occlusion by the diffuse albedo's bounces (Jimenez et al. 2016's fit)");
  cmd->add_option("--gtao-denoise", args->gtao_denoise, "XeGTAO's edge-aware denoise passes, 0 (none) to 8 (default 1)")
      ->check(CLI::Range(0, kMaxGtaoDenoisePasses));
  add_named_option(cmd, "--brdf", &args->brdf, kMaterialMixes,
                   "material mix: spec (glTF specification) or simplified (default spec)");
  cmd->add_option("--min-roughness", args->min_roughness,
                  "perceptual-roughness floor at shading: 0 is the glTF specification's (none); 0.045 reproduces "
                  "Filament-style engines (default 0)")
      ->check(CLI::Range(0.0f, 1.0f));
  cmd->add_option("--anisotropy", args->anisotropy,
                  "texture filtering's maximum anisotropy, 1 (isotropic trilinear) to 16: N = min(ceil(Pmax/Pmin), "
                  "this) probes along the footprint's major axis at the LOD of Pmax/N (default 1)")
      ->check(CLI::Range(1, 16));
  cmd->add_flag("--no-normal-maps{false}", args->features.normal_maps,
                "ignore normal textures (as renderers without them)");
  cmd->add_flag("--no-occlusion-maps{false}", args->features.occlusion_maps, "ignore occlusion textures");
  cmd->add_flag("--no-emission{false}", args->features.emission, "ignore emissive factors and textures");
  cmd->add_flag("--blend-as-opaque{false}", args->features.blend, "draw alpha BLEND materials as OPAQUE");
  add_named_option(cmd, "--culling", &args->tiled_culling, kCullingModes,
                   "tiled, or none: every light shades every pixel (default tiled)");
  add_named_option(cmd, "--shadows", &args->shadows, kShadowModes,
                   "raytraced (Embree occlusion rays, the exact answer), shadowmap (depth maps rendered and "
                   "filtered as a GPU does) or none (default raytraced)");
  add_shadow_map_option<int>(
      cmd, args, "--shadow-map-size", [](RenderArgs &a, int n) { a.shadow_map.size = n; },
      "texels per side of each shadow map (default 2048)")
      ->check(CLI::Range(16, 16384));
  add_shadow_map_option<std::string>(
      cmd, args, "--point-shadows",
      [](RenderArgs &a, const std::string &text) {
        a.shadow_map.point_layout = parse_named(kPointShadowLayouts, text, "--point-shadows");
      },
      "point lights' six maps: cube (filtered across face borders, as a cube map) or six-spots (each face "
      "clamped at its edge) (default cube)")
      ->check(CLI::IsMember({"cube", "six-spots"}));
  add_shadow_map_option<int>(
      cmd, args, "--shadow-cascades", [](RenderArgs &a, int n) { a.shadow_map.cascades = n; },
      "directional lights: split the view's depth range into this many cascades, 1..8 (default 1)")
      ->check(CLI::Range(1, 8));
  add_shadow_map_option<float>(
      cmd, args, "--cascade-lambda", [](RenderArgs &a, float lambda) { a.shadow_map.cascade_lambda = lambda; },
      "the cascades' split: lambda logarithmic + (1 - lambda) uniform (PSSM), 0..1 (default 0.5)")
      ->check(CLI::Range(0.0f, 1.0f));
  add_shadow_map_flag(cmd, args, "--stabilize-cascades", &ShadowMapSettings::stabilize_cascades,
                      "make each directional map a square around its slice's bounding sphere, snapped to whole texels");
  add_shadow_map_option<std::string>(
      cmd, args, "--shadow-depth-format",
      [](RenderArgs &a, const std::string &text) {
        a.shadow_map.format = parse_named(kDepthFormats, text, "--shadow-depth-format");
      },
      "the maps' depth format: d16 (D16_UNORM), d24 (D24_UNORM), d32f (D32_FLOAT) (default d32f)")
      ->check(CLI::IsMember({"d16", "d24", "d32f"}));
  add_shadow_map_option<std::string>(
      cmd, args, "--shadow-bias",
      [](RenderArgs &a, const std::string &text) { a.shadow_map.bias = parse_depth_bias(text); },
      "Direct3D rasterizer depth bias of the maps: DepthBias,SlopeScaledDepthBias[,DepthBiasClamp] (default 1,1.5)")
      ->type_name("C,S[,CLAMP]");
  add_shadow_map_option<float>(
      cmd, args, "--shadow-normal-offset", [](RenderArgs &a, float texels) { a.shadow_map.normal_offset = texels; },
      "move each receiver along its geometric normal by this many map texels before the lookup (default 0)")
      ->check(CLI::Range(0.0f, 64.0f));
  add_shadow_map_flag(cmd, args, "--shadow-receiver-plane", &ShadowMapSettings::receiver_plane_bias,
                      "receiver-plane depth bias: each filter tap compares the depth of the receiver's plane at its "
                      "offset (comparison filters)");
  add_shadow_map_option<std::string>(
      cmd, args, "--shadow-filter",
      [](RenderArgs &a, const std::string &text) { parse_shadow_filter(text, a.shadow_map); },
      "the maps' filter: hard (nearest texel), bilinear (SampleCmp's 2x2), pcfN (NxN texels, N odd 3..15), "
      "optimizedN (The Witness's NxN from bilinear taps, N 3, 5, 7), poisson16 or poisson64 (16 or 64 "
      "bilinear taps on a Poisson disc; -rotated: turned per pixel), or a moment map: vsm, evsm2, evsm4, msm (default "
      "bilinear)");
  add_shadow_map_option<float>(
      cmd, args, "--shadow-filter-radius", [](RenderArgs &a, float texels) { a.shadow_map.filter_radius = texels; },
      "the Poisson disc's radius in map texels (default 1.5)")
      ->check(CLI::Range(0.01f, 64.0f));
  // The moment filters' options: noted as moment options (they need a moment filter) too.
  const auto add_moment_option = [&](auto parse, const char *option, const std::string &help) {
    return cmd->add_option_function<std::string>(
        option,
        [args, option, parse](const std::string &text) {
          parse(*args, text);
          args->shadow_map_option = option;
          args->moment_option = option;
        },
        help);
  };
  add_moment_option(
      [](RenderArgs &a, const std::string &text) {
        a.shadow_map.moments.format = parse_named(kMomentFormats, text, "--shadow-moment-format");
      },
      "--shadow-moment-format",
      "how the moment map stores its values: fp32 or fp16, rounded as the GPU does (default fp32)")
      ->check(CLI::IsMember({"fp32", "fp16"}));
  add_moment_option(
      [](RenderArgs &a, const std::string &text) {
        const float sigma = parse_numbers(text, 1, 1, "--shadow-prefilter", "SIGMA")[0];
        if (!(sigma >= 0.0f && sigma <= 16.0f)) throw Error("--shadow-prefilter", "must be within [0, 16] texels");
        a.shadow_map.moments.prefilter_sigma = sigma;
      },
      "--shadow-prefilter",
      "the separable Gaussian the moment map is prefiltered with: its standard deviation in texels, 0 for none "
      "(default 1)")
      ->type_name("SIGMA");
  add_moment_option(
      [](RenderArgs &a, const std::string &text) {
        const float d = parse_numbers(text, 1, 1, "--shadow-min-deviation", "DEPTH")[0];
        if (!(d >= 0.0f)) throw Error("--shadow-min-deviation", "must be >= 0");
        a.shadow_map.moments.min_depth_deviation = d;
      },
      "--shadow-min-deviation",
      "the moment filters' variance floor as a window-depth deviation: VSM's minimum variance is its square "
      "(default 1e-4)")
      ->type_name("DEPTH");
  add_moment_option(
      [](RenderArgs &a, const std::string &text) {
        const float amount = parse_numbers(text, 1, 1, "--shadow-light-bleeding", "AMOUNT")[0];
        if (!(amount >= 0.0f && amount < 1.0f)) throw Error("--shadow-light-bleeding", "must be within [0, 1)");
        a.shadow_map.moments.light_bleeding_reduction = amount;
      },
      "--shadow-light-bleeding",
      "VSM/EVSM light-bleeding reduction: bounds below AMOUNT become 0, the rest rescaled (default 0)")
      ->type_name("AMOUNT");
  add_moment_option(
      [](RenderArgs &a, const std::string &text) {
        const std::vector<float> c = parse_numbers(text, 2, 2, "--shadow-evsm-exponents", "POSITIVE,NEGATIVE");
        if (!(c[0] > 0.0f && c[1] > 0.0f)) throw Error("--shadow-evsm-exponents", "must be > 0");
        a.shadow_map.moments.evsm_exponents = glm::vec2(c[0], c[1]);
      },
      "--shadow-evsm-exponents",
      "EVSM's positive and negative exponents, at most 42 for fp32 and 5.54 for fp16 (default 40,5 for fp32, "
      "5.54,5.54 for fp16)")
      ->type_name("POS,NEG");
  add_moment_option(
      [](RenderArgs &a, const std::string &text) {
        const std::vector<float> b = parse_numbers(text, 1, 2, "--shadow-msm-bias", "MOMENT[,DEPTH]");
        if (!(b[0] >= 0.0f && b[0] <= 1.0f)) throw Error("--shadow-msm-bias", "the moment bias must be within [0, 1]");
        a.shadow_map.moments.msm_moment_bias = b[0];
        a.shadow_map.moments.msm_depth_bias = b.size() == 2 ? b[1] : 0.0f;
        a.msm_bias_given = true;
      },
      "--shadow-msm-bias", "MSM's moment bias and depth bias (default 3e-5,0)")
      ->type_name("MOMENT[,DEPTH]");
  add_shadow_map_option<std::string>(
      cmd, args, "--shadow-maps", [](RenderArgs &a, const std::string &dir) { a.shadow_maps_dir = dir; },
      "also write each shadow map (depth per face) as an EXR in this folder, its light camera in the header");
  cmd->add_flag("--shadow-error", args->shadow_error,
                "also trace the shadow rays and write each light's shadow-map error against them to the stats "
                "(the first 8 lights; the image stays the maps')");
  cmd->add_option("--light-threshold", args->light_threshold,
                  "illuminance (lux) below which a light without range is culled; 0: never (default 1e-4)")
      ->check(CLI::NonNegativeNumber);
  add_named_option(cmd, "--precision", &args->precision, kPrecisions,
                   "shading arithmetic: float (the vectorized kernel) or double (the reference) (default float)");
  cmd->add_flag("--ground-truth", args->ground_truth,
                "the reference for measuring fast settings: --precision double --light-threshold 0 --shadows "
                "raytraced --spp 64 --filter box");
  add_named_option(cmd, "--gbuffer-normals", &args->gbuffer_normals, kNormalEncodings,
                   "normals as a GPU G-buffer stores them: float32 or oct16 (2x16-bit octahedral) (default float32)");
  add_named_option(cmd, "--gbuffer-position", &args->gbuffer_position, kPositionSources,
                   "world position: stored (interpolated) or depth (rebuilt from the depth buffer) (default stored)");
}

} // namespace dsr::app
