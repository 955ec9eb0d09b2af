// Linked into every harness: operator new throws std::bad_alloc for a request over 4 GiB, as it
// does (sooner or later) outside a sanitizer build, instead of ASan ending the run. Libraries that
// size a buffer from the file (OpenVDB's Blosc blocks) then fail the way users see them fail:
// one caught exception, one line. Storage still comes from ASan's malloc, so every other check
// stays on.
#include <cstdlib>
#include <new>

namespace {
constexpr std::size_t kLimit = std::size_t(4) << 30;
void* take(std::size_t n) {
  if (n > kLimit) throw std::bad_alloc();
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
}  // namespace

void* operator new(std::size_t n) { return take(n); }
void* operator new[](std::size_t n) { return take(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
