#pragma once
// One progress/cancel hook for every long-running step.
//
// A step calls `progress.update(stage, fraction)` at slab boundaries (never per voxel) and
// `progress.check()` where stopping is safe; check() throws voxrig::Cancelled once cancel() was
// called, so a cancelled step never returns a partial result. Implementations must be
// thread-safe: steps running on TBB call update() from worker threads.
#include <atomic>
#include <string_view>

namespace voxrig {

class Progress {
 public:
  virtual ~Progress() = default;
  /// @param stage     short name of the running step ("distance", "tree", ...)
  /// @param fraction  in [0, 1]
  virtual void update(std::string_view stage, double fraction) { (void)stage, (void)fraction; }
  /// Ask the running step to stop at its next check().
  void cancel() noexcept { cancelled_.store(true, std::memory_order_relaxed); }
  bool cancelled() const noexcept { return cancelled_.load(std::memory_order_relaxed); }
  /// Throws voxrig::Cancelled when cancel() was called.
  void check() const;

 private:
  std::atomic<bool> cancelled_{false};
};

/// The do-nothing hook used when the caller passes none.
Progress& null_progress();

}  // namespace voxrig
