// Limits that make a hostile input harmless (docs/design.md §9): every large allocation a file or a
// setting asks for is counted against a budget before it is made (src/limits/memory_budget.hpp),
// and passing the budget is a dsr::Error that names the limit and how to raise it.
#pragma once

#include <cstdint>

namespace dsr {

struct MemoryLimits {
  // --max-memory: bytes one load, render or compare may allocate for its large arrays.
  uint64_t max_memory = uint64_t(8) << 30;
  // --max-expansion: a scene may decode to at most this many bytes per byte of its files (the
  // .gltf/.glb and the buffers and images it reads), plus kExpansionAllowance. Decoded accessors,
  // textures (with their mip chains) and the geometry pass's memory for every instanced triangle
  // count; a small file that asks for gigabytes is a bomb, not a scene.
  uint64_t max_expansion = 1024;
};

constexpr uint64_t kExpansionAllowance = uint64_t(64) << 20;
} // namespace dsr
