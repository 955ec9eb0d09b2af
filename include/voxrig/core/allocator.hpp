#pragma once
// The allocator behind voxel storage.
//
// Large blocks (>= 4 MiB) are 2 MiB-aligned and advised to the kernel as huge pages, which cuts
// page faults on fresh volumes ~500x (they dominated the distance transform of a 256^3 ball).
// construct() without arguments default-initialises, so code that overwrites every voxel can
// skip the zero fill; Grid's constructors still fill explicitly unless told not to.
#include <cstddef>
#include <cstdlib>
#include <new>
#include <vector>

#include <sys/mman.h>

namespace voxrig {

template <class T>
struct VoxelAllocator {
  using value_type = T;
  VoxelAllocator() noexcept = default;
  template <class U>
  VoxelAllocator(const VoxelAllocator<U>&) noexcept {}

  T* allocate(std::size_t n) {
    if (n > std::size_t(-1) / sizeof(T)) throw std::bad_alloc();
    std::size_t bytes = n * sizeof(T);
    constexpr std::size_t kHuge = std::size_t(2) << 20;
    const bool huge = bytes >= 2 * kHuge;
    const std::size_t align = huge ? kHuge : 64;
    bytes = (bytes + align - 1) / align * align;
    void* p = std::aligned_alloc(align, bytes == 0 ? align : bytes);
    if (!p) throw std::bad_alloc();
#ifdef MADV_HUGEPAGE
    if (huge) ::madvise(p, bytes, MADV_HUGEPAGE);
#endif
    return static_cast<T*>(p);
  }
  void deallocate(T* p, std::size_t) noexcept { std::free(p); }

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
