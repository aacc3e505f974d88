#include <cctype>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#define XXH_INLINE_ALL // the header alone: no library to load at start-up
#include <xxhash.h>

#include "app/commands.hpp"
#include "app/progress.hpp"
#include "app/render_options.hpp"
#include "dsr/error.hpp"
#include "dsr/forward_pass.hpp"
#include "dsr/lights.hpp"
#include "dsr/load_gltf.hpp"
#include "dsr/output.hpp"
#include "dsr/render.hpp"
#include "image_io/image_io.hpp"
#include "limits/json_depth.hpp"
#include "output/output_paths.hpp"
#include "scene/file_access.hpp"
#include "util/clock.hpp"
#include "util/thread_arena.hpp"

namespace dsr::app {

namespace {

// XXH3, 64 bits, each input seeded with the hash of those before it: a stable fingerprint of
// bytes (not a cryptographic one: it detects changed inputs, it does not defend against crafted
// ones). FNV-1a, before, took 9 ms of a one-shot render for Igea's 6.4 MB of buffers.
uint64_t hash_bytes(const void *data, size_t size, uint64_t h) { return XXH3_64bits_withSeed(data, size, h); }

uint64_t hash_file(const std::filesystem::path &file, uint64_t h) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw Error(file.string(), "cannot read");
  XXH3_state_t state; // on the stack, as the inlined header allows; its first reset has a seed
  XXH3_INITSTATE(&state);
  XXH3_64bits_reset_withSeed(&state, h);
  std::vector<char> buffer(1 << 16);
  while (in) {
    in.read(buffer.data(), std::streamsize(buffer.size()));
    XXH3_64bits_update(&state, buffer.data(), size_t(in.gcount()));
  }
  return XXH3_64bits_digest(&state);
}

} // namespace

namespace {

// RFC 3986 percent-decoding, as glTF URIs are written ("my%20texture.png"); a malformed escape
// is kept as it stands.
std::string percent_decode(const std::string &uri) {
  std::string out;
  for (size_t i = 0; i < uri.size(); ++i) {
    const auto hex = [](char c) { return std::isxdigit(static_cast<unsigned char>(c)) != 0; };
    if (uri[i] == '%' && i + 2 < uri.size() && hex(uri[i + 1]) && hex(uri[i + 2])) {
      out += char(std::stoi(uri.substr(i + 1, 2), nullptr, 16));
      i += 2;
    } else {
      out += uri[i];
    }
  }
  return out;
}

// The JSON of a .gltf, or the JSON chunk of a .glb (header: magic, version, length; then chunk
// length, type "JSON", data); null when it is neither.
nlohmann::json scene_json(const std::filesystem::path &scene) {
  std::ifstream in(scene, std::ios::binary);
  uint32_t header[5] = {};
  in.read(reinterpret_cast<char *>(header), sizeof(header));
  if (in.gcount() == sizeof(header) && header[0] == 0x46546C67u) { // "glTF"
    constexpr uint32_t kJsonChunk = 0x4E4F534Au;                   // "JSON"
    if (header[4] != kJsonChunk || header[3] > std::filesystem::file_size(scene)) return nullptr;
    std::string text(header[3], '\0');
    in.read(text.data(), std::streamsize(text.size()));
    check_json_depth(text, scene.string());
    return nlohmann::json::parse(text, nullptr, false);
  }
  in.clear();
  in.seekg(0);
  const std::string text((std::istreambuf_iterator<char>(in)), {});
  check_json_depth(text, scene.string()); // the loader refuses it too, with the same message
  return nlohmann::json::parse(text, nullptr, false);
}

// The files a scene names that the loader would read: its buffers and images (percent-decoded;
// data URIs are inside it already), regular files inside the root, a .glb's included.
std::vector<std::filesystem::path> scene_uri_files(const std::filesystem::path &scene, const LoadOptions &load) {
  std::vector<std::filesystem::path> files;
  const nlohmann::json j = scene_json(scene);
  std::error_code ec;
  const std::filesystem::path base = std::filesystem::canonical(scene, ec).parent_path();
  const std::filesystem::path root = load.asset_root ? std::filesystem::canonical(*load.asset_root, ec) : base;
  for (const char *array : {"buffers", "images"})
    if (j.is_object() && j.contains(array) && j[array].is_array())
      for (const auto &item : j[array])
        if (item.is_object() && item.contains("uri") && item["uri"].is_string()) {
          const std::string uri = item["uri"];
          if (uri.rfind("data:", 0) == 0) continue;
          const std::filesystem::path file = std::filesystem::canonical(base / percent_decode(uri), ec);
          if (!ec && (load.allow_outside_files || inside(file, root)) && std::filesystem::is_regular_file(file, ec))
            files.push_back(file);
        }
  return files;
}

uint64_t scene_files_hash(const std::filesystem::path &scene, const LoadOptions &load) {
  uint64_t h = hash_file(scene, 0);
  for (const std::filesystem::path &file : scene_uri_files(scene, load))
    h = hash_file(file, h);
  return h;
}

} // namespace

std::string inputs_hash(const RenderArgs &args, const RenderSettings &settings, SceneCache *cache) {
  // The scene's files (hashed once per scene file when a cache is given), the settings as
  // recorded in the header, and dsr's version.
  uint64_t h;
  if (cache && cache->files_hash && cache->hashed_file == args.scene_file) {
    h = *cache->files_hash;
  } else {
    h = scene_files_hash(args.scene_file, load_options(args));
    if (cache) {
      cache->hashed_file = args.scene_file;
      cache->files_hash = h;
    }
  }
  // The lights and setup files by their contents: an edited lights file is a new input.
  for (const std::string &file : {args.lights_file, args.setup_file})
    if (!file.empty()) h = hash_file(file, h);
  const std::string text = settings_json(args, settings) + dsr_version();
  h = hash_bytes(text.data(), text.size(), h);
  std::ostringstream hex;
  hex << std::hex << std::setw(16) << std::setfill('0') << h;
  return hex.str();
}

void refuse_clobbering_inputs(const RenderArgs &args) {
  std::vector<std::pair<std::string, std::filesystem::path>> inputs = {
      {"the scene", args.scene_file}, {"the lights file", args.lights_file}, {"the setup file", args.setup_file}};
  if (std::filesystem::is_regular_file(args.scene_file))
    for (const std::filesystem::path &file : scene_uri_files(args.scene_file, load_options(args)))
      inputs.emplace_back("a file of the scene", file);
  if (!args.post.chain_file().empty()) inputs.emplace_back("the post chain", args.post.chain_file());
  refuse_clobbering({{"-o", args.output}, {"--stats", args.stats_file}, {"--png", args.png_file}}, inputs);
}

// The beauty's RGB through the chain (the edge blur reading the G-buffer), on `threads` workers
// (0: all).
PostResult post_process(const PostChain &chain, const RenderOutput &out, int threads) {
  RgbImage image;
  image.width = out.beauty.width;
  image.height = out.beauty.height;
  for (size_t c = 0; c < 3; ++c)
    image.rgb[c] = out.beauty.rgba[c];
  const bool blur = std::any_of(chain.stages.begin(), chain.stages.end(),
                                [](const PostStage &s) { return std::holds_alternative<EdgeBlurStage>(s); });
  const std::optional<PostGBuffer> gbuffer = blur ? std::optional(post_gbuffer(out.gbuffer, out.camera)) : std::nullopt;
  ThreadArena arena(threads);
  return arena.execute([&] { return apply_post_chain(chain, image, gbuffer ? &*gbuffer : nullptr); });
}

void render_to_files(const RenderArgs &args, std::ostream &log, SceneCache *cache) {
  refuse_clobbering_inputs(args);
  RenderStats stats;
  {
    StageTimer total(stats, "total");
    const ParsedRender parsed = to_settings(args);
    const RenderSettings &settings = parsed.settings;
    if (args.post.display && !args.post.given()) throw Error("--display", "needs --post (the chain it encodes)");
    const std::optional<PostChain> post_chain =
        args.post.given() ? std::optional(parse_post_options(args.post, "--post")) : std::nullopt;
    SceneCache local;
    SceneCache &c = cache ? *cache : local;
    if (!c.loaded || c.file != args.scene_file || c.scene != args.scene || c.features != args.features) {
      StageTimer timer(stats, "load");
      c.bvh.reset(); // it refers to the scene it was built for
      c.loaded.reset();
      c.loaded = std::make_unique<Scene>(load_gltf(args.scene_file, load_options(args)));
      c.file = args.scene_file;
      c.scene = args.scene;
      c.features = args.features;
      report_ignored_extensions(*c.loaded, log); // once per load
    } else {
      stats.add("scene_reused", 1);
    }
    const Scene &scene = *c.loaded;
    RenderProgress progress;
    std::optional<ProgressBar> bar;
    if (&log == &std::cerr) bar.emplace(progress, args.quiet); // a batch draws its own progress
    RenderOutput out =
        render(scene, settings, stats, {parsed.lights ? &*parsed.lights : nullptr, &c.bvh, &progress, &c.workspace});
    bar.reset();
    if (out.camera.auto_framed) log << "dsr: no camera given: framing the scene's bounds from the default direction\n";
    if (out.lights.default_added)
      log << "dsr: no lights in the scene or on the command line: using the default directional light "
             "(pi lux from over the camera's right shoulder)\n";
    std::optional<PostResult> post;
    if (post_chain) {
      StageTimer post_timer(stats, "post");
      post = post_process(*post_chain, out, settings.threads);
      for (const auto &[name, value] : post->measures)
        stats.measures["post." + name] = value;
      if (const double bad = stats.measures["post.display.non_finite_values"]; bad > 0)
        log << "dsr: " << bad << " non-finite values of the post chain's last stage were written as display code 0\n";
    }
    StageTimer timer(stats, "write");
    std::array<Plane<float>, 3> display_values;
    ExrOptions exr;
    exr.half_beauty = settings.half;
    exr.compression = args.compression;
    exr.zip_level = args.zip_level.value_or(kDefaultZipLevel);
    exr.threads = settings.threads;
    exr.layers = settings.aovs;
    exr.scene_file = args.scene_file;
    exr.settings_json = settings_json(args, settings);
    exr.inputs_hash = inputs_hash(args, settings, &c);
    exr.ignored_extensions = ignored_extensions(scene);
    stats.add("extensions_ignored", exr.ignored_extensions.size());
    for (const std::string &ext : exr.ignored_extensions)
      stats.run["ignored_extensions"] += (stats.run["ignored_extensions"].empty() ? "" : ",") + ext;
    std::ostringstream threshold;
    threshold << settings.lighting.light_threshold;
    exr.beauty_note =
        std::string(args.ground_truth ? "ground truth (--ground-truth), " : "") +
        "lit: " + (settings.lighting.precision == ShadingPrecision::Double ? "double" : "float") + " shading, " +
        (settings.lighting.light_threshold > 0.0f ? "light cut-off " + threshold.str() + " lux"
                                                  : std::string("no light cut-off")) +
        ", " + (settings.lighting.mix == MaterialMix::Simplified ? "simplified" : "spec") + " BRDF, " +
        std::to_string(out.lights.lights.size()) + " light(s), " +
        (settings.lighting.shadows == ShadowMethod::RayTraced   ? "ray-traced shadows"
         : settings.lighting.shadows == ShadowMethod::ShadowMap ? "shadow-mapped"
                                                                : "unshadowed") +
        ", emission" + (settings.lighting.ambient != glm::vec3(0.0f) ? ", ambient x occlusion" : "") +
        (has_transparency(scene) ? std::string(", alpha BLEND composited (") + transparency_name(args) + ")"
                                 : std::string());
    if (post) {
      exr.extra_channels = post_channels(*post, out.beauty.width, out.beauty.height, display_values);
      exr.post_chain = post_chain_json(*post_chain);
    }
    write_exr(args.output, out, exr);
    if (!args.png_file.empty()) {
      if (post)
        write_display_png(args.png_file, out.beauty.width, out.beauty.height, post->display);
      else
        write_png_preview(args.png_file, out.beauty);
    }
    if (!args.shadow_maps_dir.empty() && out.shadow_maps)
      stats.add("shadow_map_files",
                write_shadow_maps(args.shadow_maps_dir, *out.shadow_maps, out.lights.lights).size());
    c.workspace.gbuffer = std::move(out.gbuffer); // for the next job of a batch
    c.workspace.beauty = std::move(out.beauty);
  }
  // Whether this process opened OpenImageIO (for a texture, the PNG, ...): start-up pays for it.
  stats.run["openimageio"] = image_io_loaded() ? "loaded" : "not loaded";
  if (!args.stats_file.empty()) write_stats_json(args.stats_file, stats);
}

std::function<int()> add_render_command(CLI::App &cli) {
  auto args = std::make_shared<RenderArgs>();
  CLI::App *cmd = cli.add_subcommand("render", "Render a glTF scene to a multi-layer EXR: the lit beauty (RGBA, "
                                               "ray-traced shadows) and the G-buffer layers asked for.");
  add_view_options(cmd, args.get());
  add_output_options(cmd, args.get());
  add_lighting_options(cmd, args.get());
  add_sampling_options(cmd, args.get());
  return [args] {
    render_to_files(*args, std::cerr);
    return 0;
  };
}

} // namespace dsr::app
