// Scene loading: glTF 2.0 (.gltf and .glb) into dsr::Scene.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "dsr/limits.hpp"
#include "dsr/scene.hpp"

namespace dsr {

struct LoadOptions {
  std::optional<int> scene; // glTF scene index; default: the file's `scene`, else 0
  MemoryLimits limits;      // what the scene may decode to; passing it is an error, checked before allocating
};

// Extensions dsr implements; a file that requires any other is refused.
const std::vector<std::string> &supported_extensions();

// Throws dsr::Error naming the file, the object and the reason for any malformed input.
Scene load_gltf(const std::filesystem::path &file, const LoadOptions &options = {});

} // namespace dsr
