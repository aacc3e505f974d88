// What a scene holds and what rendering it needs: the data behind `dsr info`.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dsr/gbuffer.hpp"
#include "dsr/scene.hpp"

namespace dsr {

struct SceneInfo {
  uint64_t triangles = 0;
  size_t primitives = 0, instances = 0, materials = 0, textures = 0, images = 0, lights = 0, cameras = 0, scenes = 0;
  Bounds bounds;
  std::vector<std::string> extensions_used, extensions_required;
  std::vector<std::string> stages; // pipeline stages a default render of the scene runs
  LayerSet planes;                 // G-buffer planes a render with every AOV allocates
};

SceneInfo describe_scene(const Scene &scene);

// The layers the G-buffer holds for a render that needs `requested` (the AOVs asked for plus what
// shading reads), less what is meaningless for the scene (no uv without TEXCOORD_0, no emission
// when nothing emits). The id planes are always allocated (GBuffer::allocate).
LayerSet gbuffer_layers_needed(const Scene &scene, LayerSet requested);

} // namespace dsr
