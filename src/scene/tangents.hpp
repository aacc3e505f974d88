// Tangents for primitives that have a normal map but no TANGENT attribute, which glTF requires
// to be computed with MikkTSpace.
#pragma once

#include <cstdint>

#include "dsr/scene.hpp"

namespace dsr {

struct TangentCounters {
  uint64_t vertices_split = 0;          // vertices duplicated because their corners need different tangents
  uint64_t degenerate_uv_triangles = 0; // zero area in texture space: they contribute no direction
};

// MikkTSpace's construction (Mikkelsen 2008, mikktspace.c), in OpenGL texture space (glTF's v
// flipped, as exporters do): per triangle, the texture-space
// tangent direction fS * normalize(t31.y d1 - t21.y d2) with fS the sign of the UV area; per
// corner, that direction projected onto the vertex normal's plane, weighted by the corner angle;
// summed over the corners that share a welded vertex (equal position, normal and uv) and an
// orientation, then normalized; w = the orientation's sign. Unlike mikktspace.c, corners of one
// orientation around a vertex are merged even when they are not connected through edges.
// Vertices whose corners get different tangents are split (all attributes copied).
void generate_tangents(Primitive &prim, int texcoord, TangentCounters &counters);

} // namespace dsr
