// Which pixels of REF lie at edges that a renderer under test may legitimately place differently.
#pragma once

#include <cstdint>
#include <vector>

#include "compare/compare_image.hpp"
#include "dsr/compare.hpp"

namespace dsr {

// The rule that left a pixel out; Kept for the pixels compared.
enum class EdgeRule : uint8_t { Kept, Coverage, Instance, Material, Depth, Triangle };

struct EdgeMaskResult {
  std::vector<EdgeRule> rule; // per pixel of REF, row by row
  bool depth_rule = false;    // Silhouettes applied the depth rule (REF has Z)
};

// The mask of CompareOptions::ignore_edges over REF's layers (a pixel is tested against its 3x3
// neighbourhood, clamped to the image). Throws dsr::Error when REF lacks the id channels the mask
// needs.
EdgeMaskResult edge_mask(const CompareImage &ref, EdgeMask mask, double edge_depth);

} // namespace dsr
