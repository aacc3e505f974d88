// Fuzzes the glTF/GLB loader, then renders what it accepted (a 16x16 G-buffer and its shading,
// without shadows), so that hostile geometry and material values reach the rasterizer and the
// lighting stage too. A dsr::Error is the expected answer to bad input; anything else (a crash,
// a sanitizer report, another exception, an out-of-memory) is a finding.
#include "dsr/error.hpp"
#include "dsr/load_gltf.hpp"
#include "dsr/render.hpp"
#include "fuzz_input_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  const bool glb = size >= 4 && data[0] == 'g' && data[1] == 'l' && data[2] == 'T' && data[3] == 'F';
  const auto file = dsr::fuzz::write_input(data, size, glb ? ".glb" : ".gltf");
  try {
    dsr::LoadOptions load;
    load.limits.max_memory = uint64_t(512) << 20; // the fuzzer's RSS limit is 2 GiB
    const dsr::Scene scene = dsr::load_gltf(file, load);
    dsr::RenderSettings settings;
    settings.width = settings.height = 16;
    settings.threads = 1;
    settings.lighting.shadows = ShadowMethod::None;
    settings.max_memory = load.limits.max_memory;
    dsr::RenderStats stats;
    dsr::render(scene, settings, stats);
  } catch (const dsr::Error &) {
  }
  return 0;
}
