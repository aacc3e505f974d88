// A full-image plane: one channel of a G-buffer or an output image, structure of arrays.
#pragma once

#include <cstddef>
#include <cstring>
#include <memory>
#include <new>
#include <type_traits>
#include <utility>
#include <vector>

namespace dsr {

// std::allocator, except that a value-less construct (what resize(n) does) default-initialises:
// a plane's writer writes every element, so zero-filling it first would touch the memory twice
// (measured: 10 % of a one-shot 1080p render's CPU time). resize(n, value) and assign still fill.
template <typename T> struct PlaneAllocator : std::allocator<T> {
  using std::allocator<T>::allocator;
  template <typename U> struct rebind { using other = PlaneAllocator<U>; };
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

// Asks the kernel to back [data, data + bytes) with transparent huge pages where it can (2 MB
// pages: a 1080p plane then costs 4 page faults instead of 2,000). Only advice: no effect on
// contents, and none where THP is off.
void advise_huge_pages(void *data, size_t bytes);

// Sizes a full-image plane to n elements, their values unspecified. Growing it allocates anew (the
// old contents are not kept: a plane's writer writes every element) with the huge-page advice
// given before first touch.
template <typename T> void size_plane(Plane<T> &plane, size_t n) {
  if (plane.capacity() < n) {
    Plane<T>().swap(plane);
    plane.reserve(n);
    advise_huge_pages(plane.data(), n * sizeof(T));
  }
  plane.resize(n);
}

} // namespace dsr
