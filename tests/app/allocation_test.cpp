// The dsr program's allocation functions (src/app/huge_page_new.cpp, linked into this test as
// into the program): large allocations aligned to and advised as transparent huge pages, every
// other one as the standard library's.
#include <cstdint>
#include <fstream>
#include <new>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "dsr/plane.hpp"

namespace dsr {
namespace {

bool aligned_to(const void *p, size_t alignment) { return reinterpret_cast<uintptr_t>(p) % alignment == 0; }

// The AnonHugePages of the mapping holding p, in kB, from /proc/self/smaps.
long anon_huge_kb(const void *p) {
  std::ifstream smaps("/proc/self/smaps");
  const uintptr_t a = reinterpret_cast<uintptr_t>(p);
  bool inside = false;
  for (std::string line; std::getline(smaps, line);) {
    uintptr_t begin = 0, end = 0;
    char dash = 0;
    std::istringstream range(line);
    if (range >> std::hex >> begin >> dash >> end && dash == '-' && line.find(':') > line.find(' ')) {
      inside = a >= begin && a < end;
    } else if (inside && line.rfind("AnonHugePages:", 0) == 0) {
      return std::stol(line.substr(14));
    }
  }
  return -1;
}

bool huge_pages_on() {
  std::ifstream f("/sys/kernel/mm/transparent_hugepage/enabled");
  std::string modes;
  std::getline(f, modes);
  return !modes.empty() && modes.find("[never]") == std::string::npos;
}

TEST(Allocation, LargeAllocationsAreAlignedToHugePages) {
  for (size_t bytes : {size_t(1) << 20, (size_t(3) << 20) + 5, size_t(8) << 20}) {
    void *p = ::operator new(bytes);
    EXPECT_TRUE(aligned_to(p, kHugePageBytes)) << bytes;
    ::operator delete(p);
  }
  const std::vector<float> plane(size_t(4) << 20, 1.0f); // 16 MB through std::allocator
  EXPECT_TRUE(aligned_to(plane.data(), kHugePageBytes));
}

// The rule the program and the library's planes share: whole huge pages from a megabyte.
TEST(Allocation, PlanesAndTheProgramShareOneRule) {
  EXPECT_EQ(allocation_bytes(kHugeAllocationBytes - 1), kHugeAllocationBytes - 1);
  EXPECT_EQ(allocation_bytes(kHugeAllocationBytes), kHugePageBytes);
  EXPECT_EQ(allocation_bytes(kHugePageBytes), kHugePageBytes);
  EXPECT_EQ(allocation_bytes(kHugePageBytes + 1), 2 * kHugePageBytes);
  Plane<float> plane;
  size_plane(plane, kHugeAllocationBytes / sizeof(float)); // a 512^2 map
  EXPECT_TRUE(aligned_to(plane.data(), kHugePageBytes));
}

// Where the kernel gives transparent huge pages (enabled: madvise or always; a container may not
// show the setting), the advice gets them.
TEST(Allocation, LargeAllocationsGetHugePagesWhereTheMachineGivesThem) {
  if (!huge_pages_on()) GTEST_SKIP() << "transparent huge pages are off or not shown on this machine";
  const std::vector<float> plane(size_t(4) << 20, 1.0f); // 16 MB, touched by its fill
  EXPECT_GE(anon_huge_kb(plane.data()), 2048) << "no huge page behind a 16 MB vector";
}

TEST(Allocation, SmallAndOverAlignedAllocationsKeepTheirContract) {
  std::vector<void *> small;
  for (size_t bytes : {size_t(0), size_t(1), size_t(24), size_t(4096), size_t(1) << 19})
    small.push_back(::operator new(bytes));
  for (void *p : small) {
    EXPECT_NE(p, nullptr);
    EXPECT_TRUE(aligned_to(p, alignof(std::max_align_t)));
    ::operator delete(p);
  }
  for (size_t alignment : {size_t(64), size_t(4096), size_t(4) << 20}) {
    void *p = ::operator new(100, std::align_val_t(alignment));
    EXPECT_TRUE(aligned_to(p, alignment)) << alignment;
    ::operator delete(p, std::align_val_t(alignment));
    void *q = ::operator new[](size_t(3) << 20, std::align_val_t(alignment), std::nothrow);
    ASSERT_NE(q, nullptr);
    EXPECT_TRUE(aligned_to(q, std::max(alignment, kHugePageBytes))) << alignment;
    ::operator delete[](q, std::align_val_t(alignment));
  }
  EXPECT_THROW((void)::operator new(size_t(1) << 62), std::bad_alloc);
  EXPECT_EQ(::operator new(size_t(1) << 62, std::nothrow), nullptr);
}

} // namespace
} // namespace dsr
