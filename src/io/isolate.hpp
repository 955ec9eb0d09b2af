#pragma once
// Running a third-party reader in a child process, so that its abort or crash on a corrupt file
// becomes a one-line error instead of the end of the process.
//
// GDCM, under ITK's DICOM reader, asserts (and so aborts) on many malformed files that pass every
// check voxrig makes before it: fuzzing finds a new one within minutes. Each check we add closes
// one path; this closes the class. run_isolated() forks; the child runs `work`, which writes its
// result (small parts into an anonymous memory file; large ones, the voxels, are copied by the
// parent straight out of the child's memory with process_vm_readv) and names, through
// ChildChannel::reading(), the file it is reading now. The parent waits for it, honouring a stop
// request (Ctrl-C, SIGTERM: the child is killed and voxrig::Cancelled thrown within a tenth of a
// second), then reads the result; the child ends when the parent has it.
//
// - A voxrig error thrown in the child is rethrown in the parent with its type and message;
//   std::bad_alloc likewise.
// - A child that dies on a signal, or exits without a result, becomes ChildCrashed (an
//   InvalidData) naming the file it was reading and the signal.
// - The child writes nothing on stderr (library chatter, an assert's text, a sanitizer report)
//   unless VOXRIG_LIBRARY_STDERR=1, and its crash handlers are the system's defaults, so that a
//   fuzzer or a sanitizer in the parent does not take the child's crash for its own.
// - Where the kernel refuses the parent access to the child's memory (a seccomp filter, Yama's
//   ptrace scope 2 or 3), the child writes the large parts into the memory file on request.
// - VOXRIG_ISOLATE=0 runs `work` in this process instead (same result path, no fork): for
//   debugging and for fuzzing the library underneath, whose faults must then be seen.
//
// Cost: one fork (a few milliseconds) and one copy of the voxels (about 0.08 s for 100 MB here,
// where the memory file took 0.55 s). The child must not use TBB (its worker threads do not
// survive a fork).
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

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

/// A stretch of the result that the parent copies straight out of the child's memory.
struct PulledRegion {
  std::uint64_t offset = 0;   // in the result
  std::uint64_t address = 0;  // in the child
  std::uint64_t bytes = 0;
};

/// The child's side: where the result goes, and what it is reading.
class ChildChannel {
 public:
  ChildChannel(int result_fd, int status_fd) : result_(result_fd), status_(status_fd) {}
  /// Appends bytes to the result.
  void write(const void* data, std::size_t bytes);
  /// Appends bytes the parent copies straight out of this process's memory (one copy, no memory
  /// file: a 100 MB volume costs tens of milliseconds instead of hundreds). `data` must stay valid
  /// as long as the channel (keep() holds an object that long); the child waits until the parent
  /// has read its result. Where the kernel refuses the parent that access, the child writes the
  /// bytes to the memory file instead.
  void write_large(const void* data, std::size_t bytes);
  /// Holds `v` as long as the channel, for write_large.
  template <class T>
  const T& keep(T v) {
    auto p = std::make_shared<T>(std::move(v));
    kept_.push_back(p);
    return *p;
  }
  template <class T>
  void put(const T& v) { write(&v, sizeof v); }
  void put_string(const std::string& s);
  /// Names what is read from now on, for a crash message ("scanning", "reading").
  void reading(const std::string& phase, const std::string& file);

  // For run_isolated: the stretches written with write_large, and the result's length.
  const std::vector<PulledRegion>& pulled() const { return pulled_; }
  std::uint64_t size() const { return at_; }

 private:
  int result_, status_;
  std::uint64_t at_ = 0;
  std::vector<PulledRegion> pulled_;
  std::vector<std::shared_ptr<const void>> kept_;
};

/// The result: the memory file the child wrote and the stretches to copy out of the child, read
/// back in order by ResultReader. Its destruction releases the child, which waits for that, and
/// reaps it.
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
  /// Asks the child to write its pulled stretches into the memory file (once); false on failure.
  bool write_back();
  int fd_ = -1;
  int pid_ = -1;         // the child, released and reaped on destruction
  int release_fd_ = -1;  // closing it lets the child end
  int ack_fd_ = -1;      // the child's status pipe, for the write-back's answer
  bool written_back_ = false;
  std::uint64_t size_ = 0;
  std::vector<PulledRegion> pulled_;
};

/// Runs `work` in a child process (see above). `library` names what may crash, for the message
/// ("GDCM").
ChildResult run_isolated(const std::string& library, const std::function<void(ChildChannel&)>& work);

/// Reads a result back in order, straight from the memory file into the caller's buffers;
/// throws InvalidData past its end (a result from our own child that does not parse is a bug,
/// reported rather than trusted).
class ResultReader {
 public:
  explicit ResultReader(ChildResult& r) : r_(r) {}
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
  void pread_into(char* dst, std::size_t bytes);
  ChildResult& r_;
  std::uint64_t at_ = 0;
};

}  // namespace voxrig::detail
