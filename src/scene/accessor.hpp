// Bounds-checked reading of glTF accessors (dense and sparse) into plain arrays.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "limits/memory_budget.hpp"

namespace tinygltf {
class Model;
}

namespace dsr {

// Reads accessor `index` as up to 4 float components per element (missing ones are 0, except a
// 4th component, which is 1); normalized integers are converted by the glTF 2.0 §3.11 rules.
// `expected_components` lists the acceptable component counts (e.g. {3} for POSITION). The
// decoded array is charged to `budget` before it is allocated.
std::vector<glm::vec4> read_float_accessor(const tinygltf::Model &model, int index,
                                           std::initializer_list<int> expected_components, const std::string &where,
                                           MemoryBudget &budget);

// Reads an index accessor (unsigned byte, short or int, scalar), charged to `budget` likewise.
std::vector<uint32_t> read_index_accessor(const tinygltf::Model &model, int index, const std::string &where,
                                          MemoryBudget &budget);

} // namespace dsr
