// Every render option in one struct, filled in one place (src/app) and passed by const reference.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "dsr/camera.hpp"
#include "dsr/gbuffer.hpp"
#include "dsr/lighting_pass.hpp"
#include "dsr/lights.hpp"

namespace dsr {

struct RenderSettings {
  int width = 1280;
  int height = 720;
  int threads = 0;                     // 0: all hardware threads
  LayerSet aovs;                       // layers asked for in the EXR (beauty is always written)
  bool half = false;                   // beauty as half instead of float
  int raster_tile = 32;                // pixels per side of a rasterizer bin tile
  uint32_t triangles_per_chunk = 8192; // setup work unit; fixed, so results do not depend on threads
  CameraRequest camera;
  LightingSettings lighting;
  std::optional<std::vector<Light>> lights_file; // lights from --lights, in world space
  LightsMode lights_mode = LightsMode::Add;
};

} // namespace dsr
