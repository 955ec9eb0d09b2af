#include "voxrig/core/progress.hpp"

#include "voxrig/core/error.hpp"

namespace voxrig {

void Progress::check() const {
  if (cancelled()) throw Cancelled();
}

Progress& null_progress() {
  thread_local Progress p;
  return p;
}

}  // namespace voxrig
