// dsr command line: exit 0 on success, 1 when a check fails, 2 on bad input or usage (docs/design.md §9).
#include <iostream>

#include <CLI/CLI.hpp>

#include "app/commands.hpp"
#include "app/option_names.hpp"
#include "app/printable.hpp"
#include "dsr/error.hpp"
#include "output/atomic_file.hpp"

int main(int argc, char **argv) {
  dsr::remove_temporaries_on_signals(); // a killed write leaves no temporary behind
  CLI::App cli{"dsr: a CPU reference renderer for deferred shading (glTF 2.0 in, OpenEXR out)"};
  cli.require_subcommand(1);
  auto render = dsr::app::add_render_command(cli);
  auto info = dsr::app::add_info_command(cli);
  auto validate = dsr::app::add_validate_command(cli);
  auto compare = dsr::app::add_compare_command(cli);
  auto batch = dsr::app::add_batch_command(cli);
  auto post = dsr::app::add_post_command(cli);
  try {
    cli.parse(argc, argv);
    if (cli.got_subcommand("render")) return render();
    if (cli.got_subcommand("info")) return info();
    if (cli.got_subcommand("validate")) return validate();
    if (cli.got_subcommand("compare")) return compare();
    if (cli.got_subcommand("batch")) return batch();
    if (cli.got_subcommand("post")) return post();
  } catch (const CLI::CallForHelp &e) {
    return cli.exit(e);
  } catch (const CLI::CallForAllHelp &e) {
    return cli.exit(e);
  } catch (const CLI::ParseError &e) {
    std::cerr << "dsr: " << dsr::app::printable(e.what()) << '\n';
    return 2;
  } catch (const dsr::Error &e) { // from the run, or from an option's value as it is parsed
    std::cerr << "dsr: " << dsr::app::printable(dsr::app::with_flags(e.what())) << '\n';
    return 2;
  } catch (const std::exception &e) {
    std::cerr << "dsr: internal error: " << dsr::app::printable(e.what()) << '\n';
    return 2;
  }
  return 2;
}
