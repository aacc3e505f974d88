// A full-image plane: one channel of a G-buffer or an output image, structure of arrays.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>
#include <new>
#include <type_traits>
#include <utility>
#include <vector>

namespace dsr {

// Asks the kernel to back [data, data + bytes) with transparent huge pages where it can (2 MB
// pages: a 1080p plane then costs 4 page faults instead of 2,000). Only advice: no effect on
// contents, and none where THP is off.
void advise_huge_pages(void *data, size_t bytes);

// The size of a transparent huge page on x86-64 and AArch64 with 4 KB base pages, in bytes.
inline constexpr size_t kHugePageBytes = size_t(2) << 20;

// From this size an allocation is given huge pages: aligned to one, rounded up to whole ones (at
// worst twice the bytes asked, just over a megabyte) and advised before its first touch. On a
// paravirtualised machine a 4 KB page's first touch costs about 9 us, a 2 MB page's about 110 us.
inline constexpr size_t kHugeAllocationBytes = size_t(1) << 20;

// The bytes an allocation of `bytes` takes by that rule.
constexpr size_t allocation_bytes(size_t bytes) {
  return bytes < kHugeAllocationBytes ? bytes : (bytes + kHugePageBytes - 1) & ~(kHugePageBytes - 1);
}

// std::allocator, except that
// - a value-less construct (what resize(n) does) default-initialises: a plane's writer writes every
//   element, so zero-filling it first would touch the memory twice (measured: 10 % of a one-shot
//   1080p render's CPU time). resize(n, value) and assign still fill;
// - an allocation of kHugeAllocationBytes or more is given huge pages (allocation_bytes): with
//   malloc's alignment only the aligned middle of a plane could be, and a 1080p float plane's two
//   ragged ends cost ~500 4 KB page faults on average. (The dsr program's operator new applies the
//   same rule to all its allocations, src/app/huge_page_new.cpp; a library user's keeps its own.)
template <typename T> struct PlaneAllocator : std::allocator<T> {
  using std::allocator<T>::allocator;
  template <typename U> struct rebind { using other = PlaneAllocator<U>; };
  T *allocate(size_t n) {
    if (n * sizeof(T) < kHugeAllocationBytes) return std::allocator<T>::allocate(n);
    if (n > (PTRDIFF_MAX - kHugePageBytes) / sizeof(T)) throw std::bad_array_new_length();
    const size_t bytes = allocation_bytes(n * sizeof(T));
    void *p = ::operator new(bytes, std::align_val_t(kHugePageBytes));
    advise_huge_pages(p, bytes);
    return static_cast<T *>(p);
  }
  void deallocate(T *p, size_t n) noexcept {
    if (n * sizeof(T) < kHugeAllocationBytes) return std::allocator<T>::deallocate(p, n);
    ::operator delete(p, allocation_bytes(n * sizeof(T)), std::align_val_t(kHugePageBytes));
  }
  template <typename U> void construct(U *p) noexcept(std::is_nothrow_default_constructible_v<U>) {
    ::new (static_cast<void *>(p)) U;
#ifdef DSR_POISON_PLANES // a test build: a reader of an unwritten element reads a non-zero pattern
    std::memset(static_cast<void *>(p), 0xA5, sizeof(U));
#endif
  }
  template <typename U, typename... Args> void construct(U *p, Args &&...args) {
    ::new (static_cast<void *>(p)) U(std::forward<Args>(args)...);
  }
};

// A plane's elements are unspecified after resize(n) until written.
template <typename T> using Plane = std::vector<T, PlaneAllocator<T>>;

// Sizes a full-image plane to n elements, their values unspecified. Growing it allocates anew (the
// old contents are not kept: a plane's writer writes every element).
template <typename T> void size_plane(Plane<T> &plane, size_t n) {
  if (plane.capacity() < n) {
    Plane<T>().swap(plane);
    plane.reserve(n);
  }
  plane.resize(n);
}

} // namespace dsr
