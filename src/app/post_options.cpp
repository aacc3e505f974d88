#include <fstream>
#include <sstream>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "app/post_options.hpp"
#include "dsr/error.hpp"

namespace dsr::app {

std::filesystem::path PostOptionText::chain_file() const {
  return chain.size() > 5 && chain.ends_with(".json") ? std::filesystem::path(chain) : std::filesystem::path();
}

void add_post_options(CLI::App *cmd, PostOptionText &text, const char *chain_option) {
  cmd->add_option(chain_option, text.chain,
                  "the post chain: a JSON file (.json) or stages separated by ';', e.g. "
                  "\"exposure:auto,key=0.18;bloom:pyramid,threshold=1;tonemap:reinhard-extended;fxaa:preset=12\" "
                  "(docs/cli.md)")
      ->type_name("CHAIN");
  cmd->add_option("--display", text.display,
                  "the display image's encoding at 8 bits: srgb or gamma2.2 (default: the chain's, else srgb)")
      ->check(CLI::IsMember({"srgb", "gamma2.2"}));
}

PostChain parse_post_options(const PostOptionText &text, const char *chain_option) {
  const std::filesystem::path file = text.chain_file();
  std::string source = chain_option, chain_text = text.chain;
  if (!file.empty()) {
    std::ifstream in(file, std::ios::binary);
    if (!in) throw Error(file.string(), "cannot be read");
    std::ostringstream all;
    all << in.rdbuf();
    chain_text = all.str();
    source = file.string();
  }
  PostChain chain = parse_post_chain(chain_text, source);
  if (text.display) chain.display = *text.display == "gamma2.2" ? DisplayEncoding::Gamma22 : DisplayEncoding::Srgb;
  return chain;
}

std::string post_measures_json(const PostResult &post) {
  nlohmann::ordered_json j;
  for (const auto &[name, value] : post.measures)
    j["post"][name] = value;
  return j.dump(2) + "\n";
}

} // namespace dsr::app
