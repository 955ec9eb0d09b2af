#pragma once
// Running a third-party reader in a child process, so that its abort or crash on a corrupt file
// becomes a one-line error instead of the end of the process.
//
// GDCM, under ITK's DICOM reader, asserts (and so aborts) on many malformed files that pass every
// check voxrig makes before it: fuzzing finds a new one within minutes. Each check we add closes
// one path; this closes the class. run_isolated() forks; the child runs `work`, which writes its
// result into an anonymous memory file and names, through ChildChannel::reading(), the file it is
// reading now. The parent waits for it, honouring a stop request (Ctrl-C, SIGTERM: the child is
// killed and voxrig::Cancelled thrown within a tenth of a second), then maps the result.
//
// - A voxrig error thrown in the child is rethrown in the parent with its type and message;
//   std::bad_alloc likewise.
// - A child that dies on a signal, or exits without a result, becomes ChildCrashed (an
//   InvalidData) naming the file it was reading and the signal.
// - The child writes nothing on stderr (library chatter, an assert's text, a sanitizer report)
//   unless VOXRIG_LIBRARY_STDERR=1, and its crash handlers are the system's defaults, so that a
//   fuzzer or a sanitizer in the parent does not take the child's crash for its own.
// - VOXRIG_ISOLATE=0 runs `work` in this process instead (same result path, no fork): for
//   debugging and for fuzzing the library underneath, whose faults must then be seen.
//
// Cost: one fork (a few milliseconds) and one copy of the result through the memory file, about
// 0.3 s a GB. The child must not use TBB (its worker threads do not survive a fork).
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>

#include "voxrig/core/error.hpp"

namespace voxrig::detail {

/// "'FILE': GDCM crashed (SIGABRT, an assertion) while PHASE (...)"; sig 0 = it exited with
/// `exit_status` instead.
std::string crash_message(const std::string& library, int sig, int exit_status, const std::string& phase,
                          const std::string& file);

/// The child died (signal) or ended without a result.
class ChildCrashed : public InvalidData {
 public:
  ChildCrashed(const std::string& library, int sig, int exit_status, std::string phase, std::string file)
      : InvalidData(crash_message(library, sig, exit_status, phase, file)),
        sig_(sig), exit_status_(exit_status), phase_(std::move(phase)), file_(std::move(file)) {}
  /// The signal that ended the child (0 if it exited), its exit status, and what it last said it
  /// was doing and reading.
  int signal() const { return sig_; }
  int exit_status() const { return exit_status_; }
  const std::string& phase() const { return phase_; }
  const std::string& file() const { return file_; }

 private:
  int sig_, exit_status_;
  std::string phase_, file_;
};

/// The child's side: where the result goes, and what it is reading.
class ChildChannel {
 public:
  ChildChannel(int result_fd, int status_fd) : result_(result_fd), status_(status_fd) {}
  /// Appends bytes to the result.
  void write(const void* data, std::size_t bytes);
  template <class T>
  void put(const T& v) { write(&v, sizeof v); }
  void put_string(const std::string& s);
  /// Names what is read from now on, for a crash message ("scanning", "reading").
  void reading(const std::string& phase, const std::string& file);

 private:
  int result_, status_;
};

/// The result: the memory file the child wrote, read back in order by ResultReader. Its
/// destruction reaps the child, which by then has sent the result and is ending.
class ChildResult {
 public:
  ChildResult() = default;
  ChildResult(ChildResult&& o) noexcept;
  ChildResult& operator=(ChildResult&& o) noexcept;
  ChildResult(const ChildResult&) = delete;
  ChildResult& operator=(const ChildResult&) = delete;
  ~ChildResult();
  std::uint64_t size() const { return size_; }

 private:
  friend ChildResult run_isolated(const std::string&, const std::function<void(ChildChannel&)>&);
  friend class ResultReader;
  int fd_ = -1;
  int pid_ = -1;  // the child, reaped on destruction
  std::uint64_t size_ = 0;
};

/// Runs `work` in a child process (see above). `library` names what may crash, for the message
/// ("GDCM").
ChildResult run_isolated(const std::string& library, const std::function<void(ChildChannel&)>& work);

/// Reads a result back in order, straight from the memory file into the caller's buffers;
/// throws InvalidData past its end (a result from our own child that does not parse is a bug,
/// reported rather than trusted).
class ResultReader {
 public:
  explicit ResultReader(const ChildResult& r) : r_(r) {}
  template <class T>
  T get() {
    T v;
    read(&v, sizeof v);
    return v;
  }
  std::string get_string();
  void read(void* dst, std::size_t bytes);
  bool done() const { return at_ == r_.size_; }

 private:
  const ChildResult& r_;
  std::uint64_t at_ = 0;
};

}  // namespace voxrig::detail
