// The dsr program's global allocation functions: an allocation of kHugeAllocationBytes or more is
// given transparent huge pages by the rule the library's planes follow (include/dsr/plane.hpp):
// a one-shot 1080p render's file buffers, scene arrays and EXR buffers were a third of its CPU
// time in 4 KB page faults. The library leaves its users' allocator alone; this is the program's.
#include <algorithm>
#include <cstdlib>
#include <new>

#include "dsr/plane.hpp"

namespace {

void *allocate(size_t n, size_t alignment) {
  if (n >= dsr::kHugeAllocationBytes) {
    const size_t bytes = dsr::allocation_bytes(n);
    void *p = std::aligned_alloc(std::max(alignment, dsr::kHugePageBytes), bytes);
    if (p) dsr::advise_huge_pages(p, bytes);
    return p;
  }
  if (alignment <= alignof(std::max_align_t)) return std::malloc(n ? n : 1);
  return std::aligned_alloc(alignment, (n + alignment - 1) / alignment * alignment);
}

void *allocate_or_throw(size_t n, size_t alignment) {
  for (;;) {
    if (void *p = allocate(n, alignment)) return p;
    const std::new_handler handler = std::get_new_handler();
    if (!handler) throw std::bad_alloc();
    handler();
  }
}

} // namespace

void *operator new(size_t n) { return allocate_or_throw(n, alignof(std::max_align_t)); }
void *operator new[](size_t n) { return allocate_or_throw(n, alignof(std::max_align_t)); }
void *operator new(size_t n, std::align_val_t a) { return allocate_or_throw(n, size_t(a)); }
void *operator new[](size_t n, std::align_val_t a) { return allocate_or_throw(n, size_t(a)); }
void *operator new(size_t n, const std::nothrow_t &) noexcept { return allocate(n, alignof(std::max_align_t)); }
void *operator new[](size_t n, const std::nothrow_t &) noexcept { return allocate(n, alignof(std::max_align_t)); }
void *operator new(size_t n, std::align_val_t a, const std::nothrow_t &) noexcept { return allocate(n, size_t(a)); }
void *operator new[](size_t n, std::align_val_t a, const std::nothrow_t &) noexcept { return allocate(n, size_t(a)); }
void operator delete(void *p) noexcept { std::free(p); }
void operator delete[](void *p) noexcept { std::free(p); }
void operator delete(void *p, size_t) noexcept { std::free(p); }
void operator delete[](void *p, size_t) noexcept { std::free(p); }
void operator delete(void *p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void *p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void *p, size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void *p, size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete(void *p, const std::nothrow_t &) noexcept { std::free(p); }
void operator delete[](void *p, const std::nothrow_t &) noexcept { std::free(p); }
void operator delete(void *p, std::align_val_t, const std::nothrow_t &) noexcept { std::free(p); }
void operator delete[](void *p, std::align_val_t, const std::nothrow_t &) noexcept { std::free(p); }
