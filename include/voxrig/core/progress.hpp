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
  /// cancel() was called, or the process was asked to stop (request_stop()).
  bool cancelled() const noexcept;
  /// Throws voxrig::Cancelled when cancelled().
  void check() const;

 private:
  std::atomic<bool> cancelled_{false};
};

/// The do-nothing hook used when the caller passes none.
Progress& null_progress();

/// A process-wide stop request, async-signal-safe: the CLI's SIGINT/SIGTERM handler calls it,
/// and from then on every Progress (null_progress() too) reports cancelled(), so any running
/// step stops at its next check() and unwinds, removing its staged files.
void request_stop() noexcept;
bool stop_requested() noexcept;
/// Withdraws the request (tests).
void clear_stop_request() noexcept;

}  // namespace voxrig
