// The moment filters' maps (ShadowFilter::Vsm, Evsm2, Evsm4, Msm): built from a view's depth and
// sampled where a receiver looks them up.
#pragma once

#include "dsr/settings.hpp"
#include "dsr/shadow_maps.hpp"

namespace dsr {

// The depth a moment map's values are moments of: the light's linear depth over its range,
// (w - near) / (far - near) for view depth w, of window depth z (the window depth itself for an
// orthographic map, which is linear already). Perspective window depth crowds against 1 (at
// near = far / 1000, nine tenths of the range lie above 0.999), where moments of z^1..z^4 cannot
// be told apart in float; GPU moment maps store linear depth for that reason.
float moment_depth(const Camera &light, float z);

// Fills map.moments from map.depth as a GPU does: each texel's moments written in the moment
// format, then the separable Gaussian prefilter, across then down, each pass's result stored in
// the format again. Parallel over rows; the same result for any thread count.
void build_moment_map(ShadowMapView &map, const ShadowMapSettings &settings);

// The visibility at moment depth z (moment_depth()) of a moment map's channels `m` as sampled
// (bilinearly, by the lookup), by the settings' moment filter.
float moment_visibility(const ShadowMapSettings &settings, glm::vec4 m, float z);

} // namespace dsr
