// dsr post: a post chain on a linear image read by channel names (dsr's beauty or a GPU's HDR
// output), written as an EXR of the final linear image and each stage's layer, and a PNG.
#include <iostream>
#include <memory>
#include <sstream>

#include <CLI/CLI.hpp>

#include "app/commands.hpp"
#include "app/post_options.hpp"
#include "compare/compare_image.hpp"
#include "dsr/error.hpp"
#include "dsr/output.hpp"
#include "output/atomic_file.hpp"
#include "output/output_paths.hpp"
#include "util/thread_arena.hpp"

namespace dsr::app {
namespace {

struct PostArgs {
  std::string input, output, png_file, stats_file, channels = "R,G,B";
  PostOptionText chain;
  int threads = 0;
  uint64_t max_memory_mib = 8192;
};

// The input's linear R, G, B by name, and its A when it has one.
RgbImage read_linear_rgb(const CompareImage &image, const std::string &names, std::vector<float> &alpha) {
  std::vector<std::string> wanted;
  std::istringstream list(names);
  for (std::string name; std::getline(list, name, ',');)
    wanted.push_back(name);
  if (wanted.size() != 3) throw Error("--channels", "'" + names + "' is not three channel names R,G,B");
  RgbImage rgb;
  rgb.width = image.width;
  rgb.height = image.height;
  for (size_t c = 0; c < 3; ++c) {
    const int k = image.find(wanted[c]);
    if (k < 0) {
      std::string have;
      for (const ImageChannel &ch : image.channels)
        have += (have.empty() ? "" : ", ") + ch.name;
      throw Error(image.file.string(), "has no channel " + wanted[c] + " (it has " + have + ")");
    }
    const ImageChannel &ch = image.channels[size_t(k)];
    if (ch.code_bits > 0 || ch.integer_id)
      throw Error(image.file.string(), "channel " + ch.name +
                                           " holds integers (display codes or ids), not linear "
                                           "radiance: a post chain needs a float image");
    rgb.rgb[c].assign(ch.values.begin(), ch.values.end());
  }
  const int a = image.find("A");
  if (a >= 0 && image.channels[size_t(a)].code_bits == 0) alpha = image.channels[size_t(a)].values;
  return rgb;
}

int run_post(const PostArgs &args) {
  const PostChain chain = parse_post_options(args.chain, "--chain");
  refuse_clobbering({{"-o", args.output}, {"--png", args.png_file}, {"--stats", args.stats_file}},
                    {{"IN", args.input}, {"--chain", args.chain.chain_file()}});
  MemoryBudget budget(args.max_memory_mib << 20, "--max-memory " + std::to_string(args.max_memory_mib) + " MiB");
  std::vector<float> alpha;
  const RgbImage image = read_linear_rgb(read_compare_image(args.input, budget), args.channels, alpha);
  ThreadArena arena(args.threads);
  const PostResult post = arena.execute([&] { return apply_post_chain(chain, image); });
  const RgbImage &final_image = post.stages.back().second;
  std::array<Plane<float>, 3> display_values;
  std::vector<std::pair<std::string, const float *>> channels = {
      {"R", final_image.rgb[0].data()}, {"G", final_image.rgb[1].data()}, {"B", final_image.rgb[2].data()}};
  if (!alpha.empty()) channels.emplace_back("A", alpha.data());
  for (const auto &c : post_channels(post, image.width, image.height, display_values))
    channels.push_back(c);
  write_exr_channels(args.output, image.width, image.height, channels,
                     {{"dsr:post", post_chain_json(chain)}, {"dsr:postInput", args.input}});
  if (!args.png_file.empty()) write_display_png(args.png_file, image.width, image.height, post.display);
  for (const auto &[name, value] : post.measures)
    if (name == "display.non_finite_values" && value > 0)
      std::cerr << "dsr: " << value << " non-finite values of the last stage were written as display code 0\n";
  if (!args.stats_file.empty()) write_text_atomically(args.stats_file, post_measures_json(post));
  return 0;
}

} // namespace

std::function<int()> add_post_command(CLI::App &cli) {
  auto args = std::make_shared<PostArgs>();
  CLI::App *cmd = cli.add_subcommand(
      "post", "Apply a post-processing chain (exposure, bloom, tone mapping, FXAA) to a linear image: writes the "
              "final linear image, each stage's layer and the 8-bit display image.");
  cmd->add_option("input", args->input, "a linear float image: EXR (dsr's beauty or a GPU's HDR output), PFM, HDR")
      ->required();
  cmd->add_option("-o,--output", args->output, "the EXR to write")->required();
  cmd->add_option("--png", args->png_file, "also write the display image as an 8-bit PNG");
  cmd->add_option("--channels", args->channels, "the input's linear R, G, B channels by name (default R,G,B)");
  add_post_options(cmd, args->chain, "--chain");
  cmd->add_option("--stats", args->stats_file, "write the stages' measures (exposure, white point) as JSON");
  cmd->add_option("--threads", args->threads, "worker threads (default: all)")->check(CLI::Range(0, 1024));
  cmd->add_option("--max-memory", args->max_memory_mib, "MiB for the input's pixels (default 8192)")
      ->check(CLI::Range(uint64_t(1), uint64_t(1) << 30));
  return [args] { return run_post(*args); };
}

} // namespace dsr::app
