// Limits that make a hostile input harmless (docs/design.md §9): every large allocation a file or a
// setting asks for is counted against a budget before it is made, and passing the budget is a
// dsr::Error that names the limit and how to raise it.
#pragma once

#include <cstdint>
#include <string>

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
// An image file (EXR for dsr compare) decodes to at most this many float bytes per byte of the
// file, plus kExpansionAllowance: deflate compresses by at most about 1032:1, and a half stored
// in 2 bytes is read as a 4-byte float. A header that claims more is not a complete image.
constexpr uint64_t kMaxImageExpansion = 4096;
// What the geometry pass allocates per instanced triangle (its setup record, the binned copy, and
// clip-space, outcode and window data of up to three vertices; checked against the types where they
// are defined), an upper estimate used by the limits above.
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
