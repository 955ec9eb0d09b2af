#pragma once
// The allocator behind voxel storage.
//
// Large blocks (>= 4 MiB) are 2 MiB-aligned and advised to the kernel as huge pages, which cuts
// page faults on fresh volumes ~500x (they dominated the distance transform of a 256^3 ball).
// construct() without arguments default-initialises, so code that overwrites every voxel can
// skip the zero fill; Grid's constructors still fill explicitly unless told not to.
// Every block is counted against the memory budget (core/memory.hpp) before it is allocated.
// VoxelVector, the storage itself, can also borrow an array it does not own (zero-copy input).
#include <algorithm>
#include <cstddef>
#include <cstdlib>
#include <cstring>
#include <initializer_list>
#include <memory>
#include <new>
#include <type_traits>
#include <utility>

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

/// Storage of voxel data: a contiguous array of a trivially copyable voxel type, either owned
/// (allocated through VoxelAllocator, counted against the memory budget) or borrowed from a
/// caller that keeps it alive (a NumPy array handed to the Python module: no copy is made).
///
/// It behaves as a std::vector for what voxrig uses (size, data, iteration, indexing, resize,
/// equality). A copy is always owned, so copying a borrowed array gives an independent one.
/// Like the allocator, the sized constructor and resize() leave new elements uninitialised.
template <class T>
class VoxelVector {
  static_assert(std::is_trivially_copyable_v<T>, "voxel storage holds plain values");

 public:
  using value_type = T;
  using size_type = std::size_t;
  using iterator = T*;
  using const_iterator = const T*;
  using reference = T&;
  using const_reference = const T&;

  VoxelVector() noexcept = default;
  explicit VoxelVector(std::size_t n) { allocate(n); }
  VoxelVector(std::size_t n, const T& fill) {
    allocate(n);
    std::fill_n(data_, n, fill);
  }
  VoxelVector(std::initializer_list<T> v) {
    allocate(v.size());
    std::copy(v.begin(), v.end(), data_);
  }
  VoxelVector(const VoxelVector& o) {
    allocate(o.size_);
    if (o.size_) std::memcpy(data_, o.data_, o.size_ * sizeof(T));
  }
  VoxelVector(VoxelVector&& o) noexcept
      : data_(std::exchange(o.data_, nullptr)), size_(std::exchange(o.size_, 0)), keeper_(std::move(o.keeper_)) {}
  VoxelVector& operator=(const VoxelVector& o) {
    if (this != &o) {
      VoxelVector c(o);
      swap(c);
    }
    return *this;
  }
  VoxelVector& operator=(VoxelVector&& o) noexcept {
    VoxelVector(std::move(o)).swap(*this);
    return *this;
  }
  VoxelVector& operator=(std::initializer_list<T> v) {
    VoxelVector(v).swap(*this);
    return *this;
  }
  ~VoxelVector() { release(); }

  /// `n` values at `data`, owned by the caller; `keeper` (any object, a NumPy array say) is held
  /// as long as this storage or a move of it lives. Writes through it write the caller's array.
  static VoxelVector borrow(T* data, std::size_t n, std::shared_ptr<const void> keeper) {
    VoxelVector v;
    v.data_ = data, v.size_ = n;
    v.keeper_ = keeper ? std::move(keeper) : std::shared_ptr<const void>(data, [](const void*) {});
    return v;
  }
  /// True when the values belong to someone else (see borrow()).
  bool borrowed() const noexcept { return keeper_ != nullptr; }

  std::size_t size() const noexcept { return size_; }
  bool empty() const noexcept { return size_ == 0; }
  T* data() noexcept { return data_; }
  const T* data() const noexcept { return data_; }
  T* begin() noexcept { return data_; }
  T* end() noexcept { return data_ + size_; }
  const T* begin() const noexcept { return data_; }
  const T* end() const noexcept { return data_ + size_; }
  T& operator[](std::size_t i) noexcept { return data_[i]; }
  const T& operator[](std::size_t i) const noexcept { return data_[i]; }
  T& front() noexcept { return data_[0]; }
  const T& front() const noexcept { return data_[0]; }
  T& back() noexcept { return data_[size_ - 1]; }
  const T& back() const noexcept { return data_[size_ - 1]; }

  /// New elements are uninitialised; the values kept are copied into owned storage.
  void resize(std::size_t n) {
    if (n == size_ && !borrowed()) return;
    VoxelVector v(n);
    if (const std::size_t keep = std::min(n, size_)) std::memcpy(v.data_, data_, keep * sizeof(T));
    swap(v);
  }
  void swap(VoxelVector& o) noexcept {
    std::swap(data_, o.data_);
    std::swap(size_, o.size_);
    keeper_.swap(o.keeper_);
  }

  friend bool operator==(const VoxelVector& a, const VoxelVector& b) {
    return a.size_ == b.size_ && std::equal(a.begin(), a.end(), b.begin());
  }

 private:
  void allocate(std::size_t n) {
    if (n == 0) return;
    data_ = VoxelAllocator<T>().allocate(n);
    size_ = n;
  }
  void release() noexcept {
    if (data_ && !keeper_) VoxelAllocator<T>().deallocate(data_, size_);
    keeper_.reset();
    data_ = nullptr, size_ = 0;
  }

  T* data_ = nullptr;
  std::size_t size_ = 0;
  std::shared_ptr<const void> keeper_;  // set when borrowed
};

}  // namespace voxrig
