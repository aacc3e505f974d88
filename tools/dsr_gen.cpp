// dsr-gen: writes dsr's own scenes (the default room, the atrium and triangle-sea benchmarks).
#include <iostream>

#include <CLI/CLI.hpp>

#include "scene_gen/scene_gen.hpp"

int main(int argc, char **argv) {
  CLI::App cli{"dsr-gen: deterministic glTF scenes for dsr's tests and benchmarks"};
  cli.require_subcommand(1);
  std::string output;
  uint32_t seed = 1;
  double size = 1.0;
  auto *room = cli.add_subcommand("room", "the default scene: a small room with objects of different materials");
  auto *atrium = cli.add_subcommand("atrium", "pillars, arches and floors with Sponza-like depth complexity "
                                              "(~280k triangles at --size 1)");
  auto *sea = cli.add_subcommand("sea", "a sea of small triangles (1M+ at --size 1)");
  for (auto *cmd : {room, atrium, sea})
    cmd->add_option("-o,--output", output, "output .gltf (a .bin is written beside it)")->required();
  for (auto *cmd : {atrium, sea}) {
    cmd->add_option("--seed", seed, "random seed (default 1)");
    cmd->add_option("--size", size, "tessellation scale; triangle count grows linearly with it (default 1)")
        ->check(CLI::Range(0.0001, 100.0));
  }
  CLI11_PARSE(cli, argc, argv);
  try {
    if (cli.got_subcommand(room)) dsr::gen::write_room(output);
    if (cli.got_subcommand(atrium)) dsr::gen::write_atrium(output, seed, size);
    if (cli.got_subcommand(sea)) dsr::gen::write_triangle_sea(output, seed, size);
  } catch (const std::exception &e) {
    std::cerr << "dsr-gen: " << e.what() << '\n';
    return 2;
  }
  return 0;
}
