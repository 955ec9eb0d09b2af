// Linked into every harness: operator new throws std::bad_alloc for a request over 512 MiB, as it
// does (sooner or later) outside a sanitizer build, instead of ASan ending the run. Libraries that
// size a buffer from the file (OpenVDB's Blosc blocks) then fail the way users see them fail:
// one caught exception, one line. Storage still comes from ASan's malloc, so every other check
// stays on.
#include <cstdlib>
#include <new>

namespace {
constexpr std::size_t kLimit = std::size_t(512) << 20;  // the harnesses' voxel budget too
void* take(std::size_t n) {
  if (n > kLimit) throw std::bad_alloc();
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* try_take(std::size_t n) noexcept {
  try {
    return take(n);
  } catch (...) {
    return nullptr;
  }
}
}  // namespace

// Every unaligned form, so that what one form allocates another may free (libFuzzer itself uses
// the nothrow forms). The aligned forms stay ASan's, allocating and freeing among themselves.
void* operator new(std::size_t n) { return take(n); }
void* operator new[](std::size_t n) { return take(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept { return try_take(n); }
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept { return try_take(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
