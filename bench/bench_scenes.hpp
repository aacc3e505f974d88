// The benchmark scenes: shared third-party scenes by name ($DSR_SCENES or ../shared/scenes) and
// the generated atrium, written to the temp folder on first use.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <optional>
#include <string>

#include "scene_gen/scene_gen.hpp"

namespace dsr::bench {

inline std::filesystem::path scenes_dir() {
  if (const char *env = std::getenv("DSR_SCENES")) return env;
  return DSR_DEFAULT_SCENES_DIR;
}

// The glTF file of benchmark scene `name`, or nothing when a shared scene is not there.
inline std::optional<std::filesystem::path> scene_file(const std::string &name) {
  if (name == "atrium") {
    const auto file = std::filesystem::temp_directory_path() / "dsr_bench" / "atrium.gltf";
    if (!std::filesystem::exists(file)) gen::write_atrium(file, 1, 1.0);
    return file;
  }
  const auto file = scenes_dir() / name / (name + ".gltf");
  if (!std::filesystem::exists(file)) return std::nullopt;
  return file;
}

} // namespace dsr::bench
