#include "voxrig/core/progress.hpp"

#include <csignal>

#include "voxrig/core/error.hpp"

namespace voxrig {

namespace {
// Lock-free, so a signal handler may set it.
volatile std::sig_atomic_t g_stop = 0;
}  // namespace

void request_stop() noexcept { g_stop = 1; }
bool stop_requested() noexcept { return g_stop != 0; }
void clear_stop_request() noexcept { g_stop = 0; }

bool Progress::cancelled() const noexcept { return cancelled_.load(std::memory_order_relaxed) || stop_requested(); }

void Progress::check() const {
  if (cancelled()) throw Cancelled();
}

Progress& null_progress() {
  thread_local Progress p;
  return p;
}

}  // namespace voxrig
