#pragma once
// The allocator behind voxel storage.
//
// Large blocks (>= 4 MiB) are 2 MiB-aligned and advised to the kernel as huge pages, which cuts
// page faults on fresh volumes ~500x (they dominated the distance transform of a 256^3 ball).
// construct() without arguments default-initialises, so code that overwrites every voxel can
// skip the zero fill; Grid's constructors still fill explicitly unless told not to.
// Every block is counted against the memory budget (core/memory.hpp) before it is allocated.
#include <cstddef>
#include <cstdlib>
#include <new>
#include <vector>

#include <sys/mman.h>

#include "voxrig/core/memory.hpp"

namespace voxrig {

template <class T>
struct VoxelAllocator {
  using value_type = T;
  VoxelAllocator() noexcept = default;
  template <class U>
  VoxelAllocator(const VoxelAllocator<U>&) noexcept {}

  T* allocate(std::size_t n) {
    if (n > std::size_t(-1) / sizeof(T) - (std::size_t(2) << 20)) throw OverBudget("voxel storage: the size overflows 64 bits");
    const std::size_t bytes = rounded(n);
    detail::reserve_voxel_bytes(bytes);
    void* p = std::aligned_alloc(alignment(n), bytes);
    if (!p) {
      detail::release_voxel_bytes(bytes);
      throw std::bad_alloc();
    }
#ifdef MADV_HUGEPAGE
    if (alignment(n) > 64) ::madvise(p, bytes, MADV_HUGEPAGE);
#endif
    return static_cast<T*>(p);
  }
  void deallocate(T* p, std::size_t n) noexcept {
    detail::release_voxel_bytes(rounded(n));
    std::free(p);
  }

  static std::size_t alignment(std::size_t n) {
    constexpr std::size_t kHuge = std::size_t(2) << 20;
    return n * sizeof(T) >= 2 * kHuge ? kHuge : 64;
  }
  static std::size_t rounded(std::size_t n) {
    const std::size_t a = alignment(n), bytes = n * sizeof(T);
    return bytes == 0 ? a : (bytes + a - 1) / a * a;
  }

  template <class U>
  void construct(U* p) noexcept {
    ::new (static_cast<void*>(p)) U;  // default-initialise: no zero fill
  }
  template <class U, class... A>
  void construct(U* p, A&&... a) {
    ::new (static_cast<void*>(p)) U(std::forward<A>(a)...);
  }
  template <class U>
  bool operator==(const VoxelAllocator<U>&) const noexcept { return true; }
};

/// Storage of voxel data.
template <class T>
using VoxelVector = std::vector<T, VoxelAllocator<T>>;

}  // namespace voxrig
