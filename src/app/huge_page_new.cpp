// The dsr program's global allocation functions: an allocation of 1 MB or more is aligned to a
// transparent huge page, rounded up to whole ones and advised as huge pages before its first
// touch, as the library's planes are (include/dsr/plane.hpp). On the paravirtualised machines
// dsr runs on, the first touch of a 4 KB page costs about 9 us and of a 2 MB page about 110 us:
// a 1080p render's scene arrays, file buffers and EXR buffers were a third of its CPU time in
// page faults. The library leaves its users' allocator alone; this is the executable's.
#include <cstdlib>
#include <new>

#include "dsr/plane.hpp"

namespace {

constexpr size_t kHugeFrom = size_t(1) << 20; // bytes: from here an allocation is rounded to huge pages

void *allocate(size_t n, size_t alignment) {
  if (n >= kHugeFrom) {
    const size_t bytes = (n + dsr::kHugePageBytes - 1) & ~(dsr::kHugePageBytes - 1);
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
