// The dsr subcommands: each registers its options on the CLI11 app and runs when chosen.
#pragma once

#include <functional>

namespace CLI {
class App;
}

namespace dsr::app {

// Adds the subcommand to `cli`; the returned function runs it and gives the exit status.
std::function<int()> add_render_command(CLI::App &cli);
std::function<int()> add_info_command(CLI::App &cli);
std::function<int()> add_validate_command(CLI::App &cli);
std::function<int()> add_compare_command(CLI::App &cli);
std::function<int()> add_batch_command(CLI::App &cli);
std::function<int()> add_post_command(CLI::App &cli);

} // namespace dsr::app
