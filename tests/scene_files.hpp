// Where the tests and benchmarks find their third-party scenes: every sub-folder of the
// repository's scenes/khronos and scenes/scanned (scenes/README.md), then of $DSR_SCENES when set,
// each holding <name>.gltf or <name>.glb.
#pragma once

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace dsr::test {

inline std::vector<std::filesystem::path> scene_roots() {
  std::vector<std::filesystem::path> roots = {std::filesystem::path(DSR_SOURCE_DIR) / "scenes/khronos",
                                              std::filesystem::path(DSR_SOURCE_DIR) / "scenes/scanned"};
  if (const char *extra = std::getenv("DSR_SCENES")) roots.emplace_back(extra);
  return roots;
}

// The glTF file of the scene in folder `dir`, or nothing when the folder holds none.
inline std::optional<std::filesystem::path> scene_in(const std::filesystem::path &dir) {
  for (const char *extension : {".gltf", ".glb"}) {
    auto file = dir / (dir.filename().string() + extension);
    if (std::filesystem::is_regular_file(file)) return file;
  }
  return std::nullopt;
}

// Every scene of every root, in name order within a root.
inline std::vector<std::filesystem::path> all_scene_files() {
  std::vector<std::filesystem::path> files;
  for (const auto &root : scene_roots()) {
    if (!std::filesystem::is_directory(root)) continue;
    std::vector<std::filesystem::path> in_root;
    for (const auto &entry : std::filesystem::directory_iterator(root))
      if (auto file = scene_in(entry.path())) in_root.push_back(*file);
    std::sort(in_root.begin(), in_root.end());
    files.insert(files.end(), in_root.begin(), in_root.end());
  }
  return files;
}

// The glTF file of scene `name` from the first root that has it, or nothing.
inline std::optional<std::filesystem::path> find_scene(const std::string &name) {
  for (const auto &root : scene_roots())
    if (auto file = scene_in(root / name)) return file;
  return std::nullopt;
}

} // namespace dsr::test
