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
#include "dsr/limits.hpp"

namespace dsr {

// How alpha-BLEND fragments are ordered before they are composited (docs/design.md §7):
// Exact: every fragment of a pixel, farthest first, ties in submission order (the reference);
// SortedByObject: objects back to front by the view depth of their bounds' centre, each object's
// fragments in submission order (what a renderer that sorts draws does);
// KLayers: the k nearest fragments of each pixel composited exactly, farther ones dropped (a k-buffer).
enum class TransparencyMode : uint8_t { Exact, SortedByObject, KLayers };

// What transparent surfaces do to shadow rays. Opaque: nothing, only opaque and alpha-MASK
// surfaces cast shadows (what GPU renderers commonly do; glTF says nothing).
// Transmittance: each BLEND surface a shadow ray crosses scales the light by (1 - alpha).
enum class TransparentShadows : uint8_t { Opaque, Transmittance };

struct TransparencySettings {
  TransparencyMode mode = TransparencyMode::Exact;
  int k_layers = 4;
  TransparentShadows shadows = TransparentShadows::Opaque;
  // Memory for the fragment lists of a sample pass; exceeding it is an error, never a dropped fragment.
  uint64_t max_fragment_bytes = uint64_t(4) << 30;
  bool layers_layer = false; // keep the number of fragments composited per pixel (EXR channel `layers`)
};

// How the samples of a pixel are weighted into its value (when spp > 1): Box, over the pixel;
// Gaussian, sigma 0.5 px, radius 1.5 px, less its value at the radius (pbrt-v4's GaussianFilter);
// BlackmanHarris, 4-term, radius 2 px (a width of 4 pixels).
enum class PixelFilter : uint8_t { Box, Gaussian, BlackmanHarris };

struct RenderSettings {
  int width = 1280;
  int height = 720;
  int threads = 0;      // 0: all hardware threads
  LayerSet aovs;        // layers asked for in the EXR (beauty is always written)
  bool half = false;    // beauty as half instead of float
  int raster_tile = 32; // pixels per side of a rasterizer bin tile
  CameraRequest camera;
  LightingSettings lighting;
  std::optional<std::vector<Light>> lights_file; // lights from --lights, in world space
  LightsMode lights_mode = LightsMode::Add;
  TransparencySettings transparency;
  GBufferFormat gbuffer_format; // --gbuffer-normals, --gbuffer-position
  int spp = 1; // samples per pixel: 1 (the pixel centre), 2, 4, 8, 16 (Direct3D patterns), 64, 256, 1024
  PixelFilter filter = PixelFilter::Box;
  // Texture filtering's maximum anisotropy (EXT_texture_filter_anisotropic): 1 is isotropic
  // trilinear filtering, up to 16 probes along the footprint's major axis.
  int anisotropy = 1;
  // --max-memory: the image planes and the per-triangle memory of a render (render() estimates
  // them before allocating; fragment lists have their own limit, transparency.max_fragment_bytes).
  uint64_t max_memory = MemoryLimits{}.max_memory;
};

} // namespace dsr
