// dsr batch MANIFEST.json: many renders, resumable, shardable across machines (docs/design.md §10).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <sstream>
#include <thread>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <nlohmann/json.hpp>

#include "app/commands.hpp"
#include "app/option_names.hpp"
#include "app/printable.hpp"
#include "app/render_options.hpp"
#include "dsr/error.hpp"
#include "image_io/image_io.hpp"
#include "limits/json_depth.hpp"

namespace dsr::app {
namespace {

struct BatchArgs {
  std::string manifest, shard;
  int jobs = 0; // 0: one per hardware thread (measured faster than one job with every thread)
  bool force = false;
};

// One render of the expanded manifest.
struct Job {
  size_t index = 0;                 // in the expanded manifest, which fixes the shards
  std::string label;                // for progress and failure lines
  RenderArgs args;                  // as `dsr render` would parse them
  std::vector<std::string> outputs; // the EXR, and the stats and PNG when asked for
};

// A manifest value given to a render option: the option's long flag ("--brdf"; "scene" is the
// scene file), the value, and where the manifest gives it (for errors).
struct OptionValue {
  std::string option;
  nlohmann::json value;
  std::string where;
};

std::string value_text(const nlohmann::json &v, const std::string &where) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_number()) return v.dump();
  throw Error(where, "must be a string or a number");
}

// A value option's text as the command line spells it: a string, a number, or a list of numbers
// joined by commas (an X,Y,Z option).
std::string option_text(const nlohmann::json &v, const std::string &where) {
  if (!v.is_array()) return value_text(v, where);
  std::string text;
  for (const nlohmann::json &x : v) {
    if (!x.is_number()) throw Error(where, "a list must hold numbers only");
    text += (text.empty() ? "" : ",") + x.dump();
  }
  return text;
}

// The render arguments the values set, through the options `dsr render` defines, with their
// checks: an unknown key, a flag given anything but true or false, or a bad value is an error
// naming where the manifest gives it.
RenderArgs parse_job(const std::vector<OptionValue> &values, const std::string &job) {
  CLI::App app{"dsr batch job"};
  RenderArgs args;
  add_view_options(&app, &args);
  add_output_options(&app, &args);
  add_lighting_options(&app, &args);
  add_sampling_options(&app, &args);
  for (const OptionValue &v : values) {
    CLI::Option *option = app.get_option_no_throw(v.option);
    if (!option || v.option == "--help") throw Error(v.where, "is not a dsr render option");
    const bool flag = option->get_expected_min() == 0;
    if (flag && !v.value.is_boolean()) throw Error(v.where, "is a flag: true or false");
    const std::string text = flag ? option->get_flag_value(v.option.substr(2), v.value.get<bool>() ? "true" : "false")
                                  : option_text(v.value, v.where);
    try {
      option->add_result(text);
      option->run_callback();
    } catch (const std::exception &e) { // CLI11's and the option's own messages start with its flag
      const std::string what = e.what(), prefix = v.option + ": ";
      throw Error(v.where, what.rfind(prefix, 0) == 0 ? what.substr(prefix.size()) : what);
    }
  }
  try {
    std::vector<std::string> none;
    app.parse(none); // the checks between options (--ground-truth excludes --spp, ...)
  } catch (const CLI::Error &e) {
    throw Error(job, e.what());
  }
  return args;
}

// A manifest job expands over its "cameras" and "sizes" ("WxH") lists; the output gets
// {camera} and {size} replaced, or a _camera / _WxH suffix when the job expands and the output
// names neither. Paths are relative to the manifest. Every other key is a render option by its
// long name: a string, a number or a list of numbers for an option with a value, true or false
// for a flag. A malformed job refuses the whole manifest before anything renders.
std::vector<Job> expand_manifest(const std::filesystem::path &manifest) {
  std::ifstream in(manifest, std::ios::binary);
  if (!in) throw Error(manifest.string(), "cannot read");
  const std::string text((std::istreambuf_iterator<char>(in)), {});
  check_json_depth(text, manifest.string());
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception &e) {
    throw Error(manifest.string(), std::string("not JSON: ") + e.what());
  }
  if (!j.is_object() || !j.contains("jobs") || !j["jobs"].is_array())
    throw Error(manifest.string(), "needs {\"jobs\": [ ... ]}");
  const std::filesystem::path base = manifest.parent_path();
  const auto relative = [&](const std::string &p) {
    const std::filesystem::path path(p);
    return (path.is_absolute() ? path : base / path).string();
  };
  std::vector<Job> jobs;
  for (size_t k = 0; k < j["jobs"].size(); ++k) {
    const nlohmann::json &job = j["jobs"][k];
    const std::string where = manifest.string() + ": jobs[" + std::to_string(k) + "]";
    if (!job.is_object() || !job.contains("scene") || !job.contains("output"))
      throw Error(where, "needs \"scene\" and \"output\"");
    std::vector<OptionValue> common = {
        {"scene", relative(value_text(job["scene"], where + ".scene")), where + ".scene"}};
    std::vector<std::optional<std::string>> cameras = {std::nullopt}, sizes = {std::nullopt};
    std::vector<std::string> camera_objects; // per entry of "cameras": its JSON when it is an object
    std::string stats, png;
    for (const auto &[key, value] : job.items()) {
      const std::string at = where + "." + key;
      if (key == "scene" || key == "output") continue;
      if (key == "cameras" || key == "sizes") {
        if (!value.is_array() || value.empty()) throw Error(at, "must be a non-empty list");
        auto &list = key == "cameras" ? cameras : sizes;
        list.clear();
        for (size_t i = 0; i < value.size(); ++i) {
          const nlohmann::json &v = value[i];
          if (key == "cameras" && v.is_object()) { // a camera object, named for {camera}
            if (!v.contains("name") || !v["name"].is_string() || v["name"].get<std::string>().empty())
              throw Error(at + "[" + std::to_string(i) + "]", "a camera object needs a \"name\" for its output");
            list.emplace_back(v["name"].get<std::string>());
            nlohmann::json camera = v;
            camera.erase("name");
            camera_objects.resize(list.size());
            camera_objects.back() = camera.dump();
            continue;
          }
          list.emplace_back(value_text(v, at));
        }
        camera_objects.resize(key == "cameras" ? list.size() : camera_objects.size());
        continue;
      }
      if (key == "stats" || key == "png") { // outputs: expanded per camera and size like "output"
        (key == "stats" ? stats : png) = value_text(value, at);
        continue;
      }
      // "gltf-scene" is `dsr render --scene N`: "scene" is the file in a manifest.
      const std::string option = "--" + (key == "gltf-scene" ? std::string("scene") : key);
      const bool path = key == "lights" || key == "setup" || key == "asset-root";
      common.push_back({option, path ? nlohmann::json(relative(value_text(value, at))) : value, at});
    }
    const std::string output = value_text(job["output"], where + ".output");
    const bool expands = cameras.size() * sizes.size() > 1;
    for (size_t c = 0; c < cameras.size(); ++c)
      for (const auto &size : sizes) {
        const std::optional<std::string> &camera = cameras[c];
        const std::string camera_object = c < camera_objects.size() ? camera_objects[c] : std::string();
        // {camera} and {size} replaced, or a _camera / _WxH suffix when the job expands.
        const auto expand = [&](std::string out) {
          const auto replace = [&](const std::string &key, const std::string &with) {
            const size_t at = out.find(key);
            if (at == std::string::npos) return false;
            out.replace(at, key.size(), with);
            return true;
          };
          std::filesystem::path suffix;
          if (camera && !replace("{camera}", *camera) && expands) suffix += "_" + *camera;
          if (size && !replace("{size}", *size) && expands) suffix += "_" + *size;
          if (!suffix.empty()) {
            const std::filesystem::path p(out);
            out = (p.parent_path() / (p.stem().string() + suffix.string() + p.extension().string())).string();
          }
          return out;
        };
        Job expanded;
        expanded.index = jobs.size();
        expanded.label = relative(expand(output));
        std::vector<OptionValue> values = common;
        values.push_back({"--output", expanded.label, where + ".output"});
        expanded.outputs = {expanded.label};
        for (const auto &[option, path, key] :
             {std::tuple{"--stats", stats, ".stats"}, std::tuple{"--png", png, ".png"}})
          if (!path.empty()) {
            values.push_back({option, relative(expand(path)), where + key});
            expanded.outputs.push_back(relative(expand(path)));
          }
        if (camera)
          values.push_back({camera_object.empty() ? "--camera" : "--camera-json",
                            camera_object.empty() ? *camera : camera_object, where + ".cameras"});
        if (size) {
          const size_t x = size->find('x');
          if (x == std::string::npos) throw Error(where + ".sizes", "'" + *size + "' is not WxH");
          values.push_back({"--width", size->substr(0, x), where + ".sizes"});
          values.push_back({"--height", size->substr(x + 1), where + ".sizes"});
        }
        expanded.args = parse_job(values, where);
        jobs.push_back(std::move(expanded));
      }
  }
  // No two jobs may write one file: they would race for it (the second would also resume as
  // up to date from the first's output).
  std::map<std::string, const Job *> writer;
  for (const Job &job : jobs)
    for (const std::string &output : job.outputs) {
      std::error_code ec;
      const std::string key = std::filesystem::weakly_canonical(output, ec).lexically_normal().string();
      const auto [at, added] = writer.emplace(key, &job);
      if (!added && at->second != &job)
        throw Error(manifest.string(), "jobs " + at->second->label + " and " + job.label + " both write " + output +
                                           ": give each its own output ({camera}, {size})");
      if (!added) throw Error(manifest.string(), "job " + job.label + " writes " + output + " twice");
    }
  return jobs;
}

// A file written in full: an EXR with every chunk present and readable, a PNG that decodes, a
// JSON file that parses.
bool complete(const std::filesystem::path &file) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) return false;
  const std::string ext = file.extension().string();
  try {
    if (ext == ".exr") {
      // isComplete() checks the offset table; a truncated last chunk still passes it, so one
      // channel is decoded too (OpenEXR reads every chunk's data for it).
      Imf::InputFile in(file.c_str());
      if (!in.isComplete()) return false;
      const Imath::Box2i window = in.header().dataWindow();
      const Imf::ChannelList &channels = in.header().channels();
      if (channels.begin() == channels.end()) return false;
      const size_t width = size_t(window.max.x - window.min.x + 1);
      std::vector<float> rows(width * size_t(window.max.y - window.min.y + 1));
      Imf::FrameBuffer frame; // the first channel, as float, placed at the data window's origin
      char *origin = reinterpret_cast<char *>(rows.data()) -
                     (ptrdiff_t(window.min.x) + ptrdiff_t(window.min.y) * ptrdiff_t(width)) * ptrdiff_t(sizeof(float));
      frame.insert(channels.begin().name(), Imf::Slice(Imf::FLOAT, origin, sizeof(float), sizeof(float) * width));
      in.setFrameBuffer(frame);
      in.readPixels(window.min.y, window.max.y);
      return true;
    }
    if (ext == ".json") {
      std::ifstream in(file);
      return !nlohmann::json::parse(in, nullptr, false).is_discarded();
    }
    return image_io("checking " + file.string()).decodes_fully(file);
  } catch (const std::exception &) {
    return false;
  }
}

// Every output of the job is complete and the EXR's header records the same inputs: nothing to do.
bool up_to_date(const RenderArgs &args, SceneCache &cache) {
  for (const std::string &file : {args.output, args.stats_file, args.png_file})
    if (!file.empty() && !complete(file)) return false;
  try {
    const Imf::InputFile in(args.output.c_str());
    const auto *recorded = in.header().findTypedAttribute<Imf::StringAttribute>("dsr:inputs");
    return recorded && recorded->value() == inputs_hash(args, to_settings(args).settings, &cache);
  } catch (const std::exception &) {
    return false;
  }
}

std::string seconds(double s) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(s < 10 ? 1 : 0) << s << " s";
  return out.str();
}

int run_batch(const BatchArgs &args) {
  std::vector<Job> jobs = expand_manifest(args.manifest);
  const size_t expanded = jobs.size();
  if (!args.shard.empty()) {
    int shard = 0, count = 0;
    char slash = 0;
    std::istringstream in(args.shard);
    if (!(in >> shard >> slash >> count) || slash != '/' || count < 1 || shard < 1 || shard > count)
      throw Error("--shard", "'" + args.shard + "' is not I/N with 1 <= I <= N");
    std::erase_if(jobs, [&](const Job &j) { return j.index % size_t(count) != size_t(shard - 1); });
  }
  const int hardware = int(std::max(1u, std::thread::hardware_concurrency()));
  const int parallel = std::clamp(args.jobs > 0 ? args.jobs : hardware, 1, std::max(1, int(jobs.size())));
  const bool terminal = isatty(STDERR_FILENO);
  const auto start = std::chrono::steady_clock::now();
  std::mutex mutex;
  std::atomic<size_t> next{0};
  size_t done = 0, skipped = 0;
  std::vector<std::string> failures;
  const auto progress = [&](const std::string &what) { // with the mutex held
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const double eta = done ? elapsed / double(done) * double(jobs.size() - done) : 0.0;
    std::ostringstream line;
    line << done << "/" << jobs.size() << " done, elapsed " << seconds(elapsed);
    if (done && done < jobs.size()) line << ", about " << seconds(eta) << " left";
    if (terminal) {
      const int width = 24, filled = jobs.empty() ? width : int(double(width) * double(done) / double(jobs.size()));
      std::cerr << "\r\033[K[" << std::string(size_t(filled), '#') << std::string(size_t(width - filled), '.') << "] "
                << line.str() << "  " << printable(what) << std::flush;
    } else {
      std::cerr << "dsr batch: " << line.str() << " (" << printable(what) << ")\n";
    }
  };
  const auto worker = [&] {
    SceneCache cache; // consecutive jobs of one scene reuse it and its BVH
    for (size_t k; (k = next++) < jobs.size();) {
      const Job &job = jobs[k];
      std::string outcome;
      try {
        RenderArgs render_args = job.args;
        if (render_args.threads == 0) render_args.threads = std::max(1, hardware / parallel);
        if (!args.force && up_to_date(render_args, cache)) {
          outcome = "skipped, up to date: " + job.label;
          std::lock_guard lock(mutex);
          ++skipped;
        } else {
          std::ostringstream log; // the render's notes, kept off the progress line
          render_to_files(render_args, log, &cache);
          outcome = job.label;
        }
      } catch (const std::exception &e) {
        outcome = "FAILED: " + job.label;
        std::lock_guard lock(mutex);
        failures.push_back(with_flags(e.what()));
      }
      std::lock_guard lock(mutex);
      ++done;
      progress(outcome);
    }
  };
  {
    std::lock_guard lock(mutex);
    progress(std::to_string(jobs.size()) + " of " + std::to_string(expanded) + " jobs, " + std::to_string(parallel) +
             " at a time");
  }
  std::vector<std::thread> threads;
  for (int t = 1; t < parallel; ++t)
    threads.emplace_back(worker);
  worker();
  for (auto &t : threads)
    t.join();
  if (terminal) std::cerr << "\n";
  std::cerr << "dsr batch: " << done - skipped - failures.size() << " rendered, " << skipped << " up to date, "
            << failures.size() << " failed\n";
  for (const std::string &f : failures)
    std::cerr << "dsr batch: failed: " << printable(f) << "\n";
  return failures.empty() ? 0 : 1;
}

} // namespace

std::function<int()> add_batch_command(CLI::App &cli) {
  auto args = std::make_shared<BatchArgs>();
  CLI::App *cmd = cli.add_subcommand("batch", "Render every job of a manifest {\"jobs\": [{\"scene\", \"output\", "
                                              "<render options>}]}; resumes, skipping up-to-date outputs.");
  cmd->add_option("manifest", args->manifest, "manifest JSON file (paths in it are relative to it)")->required();
  cmd->add_option("--shard", args->shard, "run shard I of N: the jobs whose index modulo N is I - 1");
  cmd->add_option("--jobs", args->jobs,
                  "jobs rendered at once, each with its share of the threads (default: one per hardware thread)")
      ->check(CLI::Range(1, 1024));
  cmd->add_flag("--force", args->force, "render even when the output is up to date");
  return [args] { return run_batch(*args); };
}

} // namespace dsr::app
