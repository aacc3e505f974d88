// Triangle setup and binning (the job of llvmpipe's lp_setup_tri.c): instances culled by their
// bounds, vertices transformed to clip space, triangles clipped, projected, snapped to 1/256 pixel,
// culled by facing and area, and binned to the raster tiles they may cover (docs/design.md §3).
#pragma once

#include "dsr/camera.hpp"
#include "dsr/scene.hpp"
#include "geometry/bins.hpp"

namespace dsr {

// The triangles of the pass `kind` draws, binned with pixel bounds that hold every sample
// position of `span`. Uses `work`'s memory (the returned chunks live there) and the calling
// thread's TBB arena; the result does not depend on the thread count. Throws dsr::Error for a
// size, tile or span outside its range.
Bins setup_triangles(const Scene &scene, const Camera &camera, const RasterParams &params, PassKind kind,
                     SampleSpan span, GeometryWorkspace::Buffers &work);

} // namespace dsr
