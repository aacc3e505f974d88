// A whole render: scene -> geometry pass -> beauty, with the stats of every stage.
#pragma once

#include <filesystem>
#include <vector>

#include "dsr/camera.hpp"
#include "dsr/gbuffer.hpp"
#include "dsr/scene.hpp"
#include "dsr/settings.hpp"
#include "dsr/stats.hpp"

namespace dsr {

// Linear HDR radiance, one plane per channel; A is coverage.
struct Image {
  int width = 0, height = 0;
  std::array<std::vector<float>, 4> rgba;
};

struct RenderOutput {
  Camera camera;
  GBuffer gbuffer;
  Image beauty;
};

// Until the lighting stage lands, the beauty is the unlit base color plus emission.
Image compose_unlit_beauty(const GBuffer &gbuffer);

// Runs the pipeline with settings.threads worker threads; adds timings and counters to stats.
RenderOutput render(const Scene &scene, const RenderSettings &settings, RenderStats &stats);

} // namespace dsr
