#pragma once
// All-or-nothing output files.
//
// Writers put their files into a private temporary folder beside the destination, under their
// final names (so formats with detached data files, .nhdr and .mhd, reference the right name),
// and commit() renames them into place. Until commit() nothing appears at the destination; an
// exception or an early return removes the temporary folder, so a failure never leaves a
// half-written output behind.
#include <filesystem>
#include <string>
#include <vector>

namespace voxrig {

class AtomicOutput {
 public:
  /// @param destination  the final path of the main output file
  explicit AtomicOutput(const std::filesystem::path& destination);
  ~AtomicOutput();
  AtomicOutput(const AtomicOutput&) = delete;
  AtomicOutput& operator=(const AtomicOutput&) = delete;

  /// Where the writer writes the main file (same file name as the destination).
  std::filesystem::path path() const { return staging_ / destination_.filename(); }
  /// The staging folder, for writers that add side files (detached data).
  const std::filesystem::path& staging() const { return staging_; }
  /// Moves every staged file into the destination folder. Throws IoError, or Cancelled when the
  /// process was asked to stop (request_stop()): an interrupted command replaces nothing.
  void commit();

 private:
  std::filesystem::path destination_;
  std::filesystem::path staging_;
  bool committed_ = false;
};

/// Input protection, for processes that run one command (the CLI turns it on in main()): the
/// readers mark every file they read with protect_input(), and from then on an AtomicOutput (and
/// a frame folder) refuses a destination that is one of them, also through a symbolic or hard
/// link, so that `-o` never replaces what the command reads. Off by default, so a long-lived
/// host (the editor, the Python module) may rewrite a file it read earlier. Thread-safe.
void enable_input_protection();
void protect_input(const std::filesystem::path& path);
/// Throws InvalidArgument when `destination` is a protected input.
void check_not_input(const std::filesystem::path& destination);

/// Staging folders of this process (AtomicOutput's, and a frame sequence's: register_staging),
/// so that a process ended at once after Ctrl-C can remove them first (remove_all_staging).
/// Thread-safe.
void register_staging(const std::filesystem::path& folder);
void unregister_staging(const std::filesystem::path& folder);
/// Removes every registered staging folder, after any commit in progress has finished (waiting
/// up to `wait_ms`): what an interrupted command leaves is its earlier outputs, whole.
void remove_all_staging(int wait_ms = 2000) noexcept;

/// Held while files move from staging into place (AtomicOutput::commit takes it too), so that
/// remove_all_staging never ends a process half-way through a commit.
class CommitSection {
 public:
  CommitSection();
  ~CommitSection();
  CommitSection(const CommitSection&) = delete;
  CommitSection& operator=(const CommitSection&) = delete;
};

/// Removes the staging left in `folder` by voxrig processes that are no longer running (a
/// kill -9, a power cut): `.voxrig-tmp-PID-N` and `.voxrig-frames-PID` whose PID is not a live
/// process. Called whenever a new output is staged there. Returns how many it removed.
int remove_stale_staging(const std::filesystem::path& folder) noexcept;

/// Writes `text` to `path` atomically. Throws IoError.
void write_text_file(const std::filesystem::path& path, const std::string& text);
/// Writes `text` straight to `file`, for a writer that stages its output itself (AtomicOutput's
/// path() or staging()); errors name `shown` (the file as the user knows it; `file` if empty).
/// Throws IoError.
void write_text_in_place(const std::filesystem::path& file, const std::string& text,
                         const std::filesystem::path& shown = {});

}  // namespace voxrig
