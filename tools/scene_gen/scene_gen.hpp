// Deterministic generators for dsr's own test and benchmark scenes, written as glTF 2.0
// (.gltf JSON plus one .bin buffer). The same seed and size give byte-identical files.
#pragma once

#include <cstdint>
#include <filesystem>

namespace dsr::gen {

// The default scene: a small room (floor, walls, ceiling) with a few objects of different
// materials (dielectric, metal, rough, emissive), a point light and a camera.
void write_room(const std::filesystem::path &gltf);

// An atrium of pillars, arches and stacked floors around an open court, with the depth
// complexity of Crytek Sponza. `size` scales the tessellation: 1.0 gives about 280k triangles.
void write_atrium(const std::filesystem::path &gltf, uint32_t seed, double size);

// A sea of small randomly oriented triangles over a rippled plane: `size` 1.0 gives 1M+ triangles.
void write_triangle_sea(const std::filesystem::path &gltf, uint32_t seed, double size);

} // namespace dsr::gen
