// Scene loading: glTF 2.0 (.gltf and .glb) into dsr::Scene.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "dsr/limits.hpp"
#include "dsr/scene.hpp"

namespace dsr {

// Material features a renderer under test may lack; each one off loads the scene as that renderer
// sees it (the textures it would not read are not decoded).
struct MaterialFeatures {
  bool normal_maps = true;    // off: normalTexture ignored (N from the vertex normals)
  bool occlusion_maps = true; // off: occlusionTexture ignored
  bool emission = true;       // off: emissiveFactor and emissiveTexture ignored
  bool blend = true;          // off: alphaMode BLEND drawn as OPAQUE
  bool operator==(const MaterialFeatures &) const = default;
};

struct LoadOptions {
  std::optional<int> scene; // glTF scene index; default: the file's `scene`, else 0
  MaterialFeatures features;
  // Buffer and image URIs must resolve (percent-decoded, symlinks followed) inside the glTF file's
  // folder, or inside asset_root when given; allow_outside_files lifts the rule.
  std::optional<std::filesystem::path> asset_root;
  bool allow_outside_files = false;
  MemoryLimits limits; // what the scene may decode to; passing it is an error, checked before allocating
};

// Extensions dsr implements; a file that requires any other is refused.
const std::vector<std::string> &supported_extensions();

// The file's extensionsUsed that dsr does not implement (it renders as if they were absent), in
// the file's order.
std::vector<std::string> ignored_extensions(const Scene &scene);

// Throws dsr::Error naming the file, the object and the reason for any malformed input.
Scene load_gltf(const std::filesystem::path &file, const LoadOptions &options = {});

} // namespace dsr
