#include "limits/memory_budget.hpp"

#include <algorithm>

#include "dsr/error.hpp"

namespace dsr {

std::string format_bytes(uint64_t bytes) {
  if (bytes < (uint64_t(1) << 20)) return std::to_string(bytes) + " bytes";
  return std::to_string((bytes + (uint64_t(1) << 19)) >> 20) + " MiB";
}

void MemoryBudget::charge(uint64_t bytes, const std::string &where, const std::string &what) {
  if (bytes > limit_ - std::min(used_, limit_))
    throw Error(where, what + " needs " + format_bytes(bytes) + ", which" +
                           (used_ ? " with the " + format_bytes(used_) + " already allocated" : std::string()) +
                           " passes the limit of " + format_bytes(limit_) + " (" + limit_name_ + ")");
  used_ += bytes;
}

} // namespace dsr
