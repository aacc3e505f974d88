// The budget every large allocation is charged to before it is made, and the estimates it is
// charged with (the limits themselves are public: include/dsr/limits.hpp).
#pragma once

#include <cstdint>
#include <string>

#include "dsr/limits.hpp"

namespace dsr {

// An image file (EXR for dsr compare) decodes to at most this many float bytes per byte of the
// file, plus kExpansionAllowance: deflate compresses by at most about 1032:1, and a half stored
// in 2 bytes is read as a 4-byte float. A header that claims more is not a complete image.
constexpr uint64_t kMaxImageExpansion = 4096;
// What the geometry pass allocates per instanced triangle (its setup record, the binned copy, and
// clip-space, outcode and window data of up to three vertices; checked against the types where they
// are defined), an upper estimate charged to the budgets.
constexpr uint64_t kBytesPerInstancedTriangle = 272;

// Counts bytes against a limit; charge() throws before an allocation would pass it.
class MemoryBudget {
public:
  // `limit_name` says what sets the limit, for the message ("--max-memory 8192 MiB").
  MemoryBudget(uint64_t limit, std::string limit_name) : limit_(limit), limit_name_(std::move(limit_name)) {}

  // `bytes` about to be allocated for `what` at `where` (a file and object, as dsr::Error takes).
  void charge(uint64_t bytes, const std::string &where, const std::string &what);

private:
  uint64_t limit_, used_ = 0;
  std::string limit_name_;
};

// "8192 MiB" (or bytes when below 1 MiB), for messages.
std::string format_bytes(uint64_t bytes);

} // namespace dsr
