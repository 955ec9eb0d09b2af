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
  /// Moves every staged file into the destination folder. Throws IoError.
  void commit();

 private:
  std::filesystem::path destination_;
  std::filesystem::path staging_;
  bool committed_ = false;
};

/// Writes `text` to `path` atomically. Throws IoError.
void write_text_file(const std::filesystem::path& path, const std::string& text);

}  // namespace voxrig
