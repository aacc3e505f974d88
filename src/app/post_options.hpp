// The post chain's options, shared by dsr post (--chain) and dsr render (--post): the chain as a
// JSON file or its compact form, and the display encoding.
#pragma once

#include <filesystem>
#include <optional>
#include <string>

#include "dsr/post.hpp"

namespace CLI {
class App;
}

namespace dsr::app {

struct PostOptionText {
  std::string chain;                  // a file ending in .json, or the compact form
  std::optional<std::string> display; // srgb or gamma2.2: overrides the chain's
  bool given() const { return !chain.empty(); }
  // The JSON file the chain is read from, or empty.
  std::filesystem::path chain_file() const;
};

// Adds `chain_option` (--chain or --post) and --display to `cmd`.
void add_post_options(CLI::App *cmd, PostOptionText &text, const char *chain_option);

// The chain the options give; throws dsr::Error naming the file or option, the stage and the field.
PostChain parse_post_options(const PostOptionText &text, const char *chain_option);

// The result's measures as a JSON object {"post": {name: value}}.
std::string post_measures_json(const PostResult &post);

} // namespace dsr::app
