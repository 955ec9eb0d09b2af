// Running a third-party reader in a child process (see isolate.hpp).
#include "isolate.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/mman.h>  // memfd_create
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/uio.h>  // process_vm_readv
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <new>
#include <utility>

#include "voxrig/core/memory.hpp"
#include "voxrig/core/progress.hpp"

// Present only in sanitizer builds: libFuzzer registers a death callback that writes a crash
// artifact, which a dying child must not run.
extern "C" void __sanitizer_set_death_callback(void (*)(void)) __attribute__((weak));

namespace voxrig::detail {
namespace {

// Writes all of it, or returns false (the reader went away).
bool write_all(int fd, const void* data, std::size_t n) {
  const char* p = static_cast<const char*>(data);
  while (n > 0) {
    const ssize_t w = ::write(fd, p, n);
    if (w < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    p += w, n -= std::size_t(w);
  }
  return true;
}

// Status records on the pipe: one type byte, a 32-bit length, the payload.
void send_record(int fd, char type, const std::string& payload) {
  const std::uint32_t n = std::uint32_t(payload.size());
  std::string rec(1, type);
  rec.append(reinterpret_cast<const char*>(&n), 4);
  rec += payload;
  if (!write_all(fd, rec.data(), rec.size())) ::_exit(3);
}

// The error kinds that cross the process boundary, most derived first.
void send_current_exception(int fd) {
  try {
    throw;
  } catch (const Cancelled&) {
    send_record(fd, 'E', std::string("C"));
  } catch (const OverBudget& e) {
    send_record(fd, 'E', std::string("B") + e.what());
  } catch (const InvalidArgument& e) {
    send_record(fd, 'E', std::string("A") + e.what());
  } catch (const InvalidData& e) {
    send_record(fd, 'E', std::string("D") + e.what());
  } catch (const IoError& e) {
    send_record(fd, 'E', std::string("I") + e.what());
  } catch (const std::bad_alloc&) {
    send_record(fd, 'E', std::string("M"));
  } catch (const std::exception& e) {
    send_record(fd, 'E', std::string("X") + e.what());
  } catch (...) {
    send_record(fd, 'E', std::string("X") + "an unknown exception");
  }
}

[[noreturn]] void rethrow_kind(char kind, const std::string& message) {
  switch (kind) {
    case 'C': throw Cancelled();
    case 'B': throw OverBudget(message);
    case 'A': throw InvalidArgument(message);
    case 'D': throw InvalidData(message);
    case 'I': throw IoError(message);
    case 'M': throw std::bad_alloc();
    default: throw Error(message);
  }
}

// Waits for the child to end (through interrupted waits); its wait status.
int wait_child(pid_t pid) {
  int st = 0;
  while (::waitpid(pid, &st, 0) < 0 && errno == EINTR) {
  }
  return st;
}

bool library_stderr() {
  const char* e = std::getenv("VOXRIG_LIBRARY_STDERR");
  return e && *e == '1';
}

bool isolation_on() {
  const char* e = std::getenv("VOXRIG_ISOLATE");
  return !(e && *e == '0');
}

[[noreturn]] void child_main(int result_fd, int status_fd, int release_fd,
                             const std::function<void(ChildChannel&)>& work) {
  // Die with the parent; let a crash kill this process quietly.
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);
  for (int s : {SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT, SIGTRAP, SIGSYS, SIGINT, SIGTERM}) ::signal(s, SIG_DFL);
  ::signal(SIGPIPE, SIG_DFL);
  if (__sanitizer_set_death_callback) __sanitizer_set_death_callback(nullptr);
  if (!library_stderr()) {
    const int null = ::open("/dev/null", O_WRONLY);
    if (null >= 0) ::dup2(null, 2), ::close(null);
  }
  ChildChannel ch(result_fd, status_fd);
  try {
    work(ch);
    // The result's full length (the pulled stretches are holes in the file until written back).
    if (::ftruncate(result_fd, off_t(ch.size())) != 0) throw IoError("cannot size the result");
    for (const PulledRegion& r : ch.pulled())
      send_record(status_fd, 'P', std::string(reinterpret_cast<const char*>(&r), sizeof r));
    send_record(status_fd, 'K', "");
  } catch (...) {
    send_current_exception(status_fd);
    ::_exit(0);
  }
  // Wait while the parent copies the pulled stretches out of this process; 'W' asks for them in
  // the memory file instead; the end of the pipe releases this process.
  char c;
  for (;;) {
    const ssize_t n = ::read(release_fd, &c, 1);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    if (c == 'W') {
      bool ok = true;
      for (const PulledRegion& r : ch.pulled()) {
        const char* p = reinterpret_cast<const char*>(r.address);
        for (std::uint64_t done = 0; ok && done < r.bytes;) {
          const ssize_t w = ::pwrite(result_fd, p + done, std::size_t(r.bytes - done), off_t(r.offset + done));
          if (w < 0 && errno == EINTR) continue;
          if (w <= 0) ok = false;
          else done += std::uint64_t(w);
        }
      }
      const char ack = ok ? 'w' : 'x';
      if (!write_all(status_fd, &ack, 1)) break;
    }
  }
  ::_exit(0);  // no atexit handlers, no static destructors of the parent's libraries
}

std::string signal_name(int sig) {
  switch (sig) {
    case SIGSEGV: return "SIGSEGV, a memory fault";
    case SIGABRT: return "SIGABRT, an assertion";
    case SIGBUS: return "SIGBUS";
    case SIGFPE: return "SIGFPE, an arithmetic fault";
    case SIGILL: return "SIGILL";
    case SIGKILL: return "SIGKILL, probably out of memory";
    default: return "signal " + std::to_string(sig);
  }
}

}  // namespace

std::string crash_message(const std::string& library, int sig, int exit_status, const std::string& phase,
                          const std::string& file) {
  const std::string how = sig ? "crashed (" + signal_name(sig) + ")"
                              : "ended without a result (exit status " + std::to_string(exit_status) + ")";
  return (file.empty() ? "" : "'" + file + "': ") + library + " " + how + " while " + (phase.empty() ? "reading" : phase) +
         " (corrupt data that voxrig's own checks let through)";
}

namespace {

struct Fd {
  int fd = -1;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

}  // namespace

void ChildChannel::write(const void* data, std::size_t bytes) {
  if (!pulled_.empty() && ::lseek(result_, off_t(at_), SEEK_SET) < 0)  // past a hole
    throw IoError(std::string("cannot hand a result to the parent process: ") + std::strerror(errno));
  if (!write_all(result_, data, bytes)) throw IoError(std::string("cannot hand a result to the parent process: ") + std::strerror(errno));
  at_ += bytes;
}

void ChildChannel::write_large(const void* data, std::size_t bytes) {
  if (status_ < 0) return write(data, bytes);  // in process: nothing to pull from
  pulled_.push_back({at_, reinterpret_cast<std::uintptr_t>(data), bytes});
  at_ += bytes;
}

void ChildChannel::put_string(const std::string& s) {
  put(std::uint64_t(s.size()));
  write(s.data(), s.size());
}

void ChildChannel::reading(const std::string& phase, const std::string& file) {
  if (status_ >= 0) send_record(status_, 'R', phase + '\n' + file);
}

ChildResult::ChildResult(ChildResult&& o) noexcept
    : fd_(std::exchange(o.fd_, -1)), pid_(std::exchange(o.pid_, -1)), release_fd_(std::exchange(o.release_fd_, -1)),
      ack_fd_(std::exchange(o.ack_fd_, -1)), written_back_(o.written_back_), size_(std::exchange(o.size_, 0)),
      pulled_(std::move(o.pulled_)) {}
ChildResult& ChildResult::operator=(ChildResult&& o) noexcept {
  if (this != &o) {
    this->~ChildResult();
    new (this) ChildResult(std::move(o));
  }
  return *this;
}
ChildResult::~ChildResult() {
  if (fd_ >= 0) ::close(fd_);
  if (release_fd_ >= 0) ::close(release_fd_);  // the child sees the end of the pipe and ends
  if (ack_fd_ >= 0) ::close(ack_fd_);
  if (pid_ > 0) wait_child(pid_);
}

bool ChildResult::write_back() {
  if (written_back_) return true;
  const char w = 'W';
  char ack = 0;
  if (release_fd_ < 0 || !write_all(release_fd_, &w, 1)) return false;
  for (;;) {
    const ssize_t n = ::read(ack_fd_, &ack, 1);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0 || ack != 'w') return false;
    break;
  }
  written_back_ = true;
  return true;
}

ChildResult run_isolated(const std::string& library, const std::function<void(ChildChannel&)>& work) {
  Fd result{::memfd_create("voxrig-child-result", MFD_CLOEXEC)};
  if (result.fd < 0) throw IoError(std::string("cannot create a memory file: ") + std::strerror(errno));

  ChildResult out;
  std::string status;  // the records the child sent
  if (!isolation_on()) {
    ChildChannel ch(result.fd, -1);
    work(ch);  // errors propagate as they are
  } else {
    int p[2], q[2];
    if (::pipe2(p, O_CLOEXEC) != 0) throw IoError(std::string("cannot create a pipe: ") + std::strerror(errno));
    Fd rd{p[0]}, wr{p[1]};
    if (::pipe2(q, O_CLOEXEC) != 0) throw IoError(std::string("cannot create a pipe: ") + std::strerror(errno));
    Fd release_rd{q[0]}, release_wr{q[1]};
    const pid_t pid = ::fork();
    if (pid < 0) throw IoError(std::string("cannot start a reader process: ") + std::strerror(errno));
    if (pid == 0) {
      ::close(rd.fd), ::close(release_wr.fd);
      child_main(result.fd, wr.fd, release_rd.fd, work);
    }
    ::close(wr.fd), wr.fd = -1;
    ::close(release_rd.fd), release_rd.fd = -1;
    auto reap = [&](bool kill_first) {
      if (kill_first) ::kill(pid, SIGKILL);
      return wait_child(pid);
    };
    // The records: what the child reads now, the stretches to pull, then its end ('K': the result
    // is complete, and the child waits until the ChildResult releases it; 'E': an error).
    std::string phase, file;
    char end = 0;
    std::string error;
    std::size_t parsed = 0;
    auto parse = [&] {
      while (end == 0 && parsed + 5 <= status.size()) {
        std::uint32_t len;
        std::memcpy(&len, status.data() + parsed + 1, 4);
        if (parsed + 5 + len > status.size()) break;
        const char type = status[parsed];
        std::string payload = status.substr(parsed + 5, len);
        parsed += 5 + len;
        if (type == 'P' && payload.size() == sizeof(PulledRegion)) {
          PulledRegion r;
          std::memcpy(&r, payload.data(), sizeof r);
          out.pulled_.push_back(r);
        } else if (type == 'R') {
          const auto nl = payload.find('\n');
          phase = payload.substr(0, nl), file = nl == std::string::npos ? "" : payload.substr(nl + 1);
        } else if (type == 'E' || type == 'K') {
          end = type, error = std::move(payload);
        }
      }
    };
    char buf[4096];
    while (end == 0) {
      if (stop_requested()) {
        reap(true);
        throw Cancelled();
      }
      pollfd pf{rd.fd, POLLIN, 0};
      const int r = ::poll(&pf, 1, 100);
      if (r < 0 && errno != EINTR) {
        reap(true);
        throw IoError(std::string("cannot wait for a reader process: ") + std::strerror(errno));
      }
      if (r <= 0) continue;
      const ssize_t n = ::read(rd.fd, buf, sizeof buf);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) break;  // the child closed its end: it has ended
      status.append(buf, std::size_t(n));
      parse();
    }
    if (end == 'K') {
      out.pid_ = pid;  // released and reaped with the result, once the caller has read it
      out.release_fd_ = release_wr.fd, release_wr.fd = -1;
      out.ack_fd_ = rd.fd, rd.fd = -1;
    } else {
      const int st = reap(false);
      if (stop_requested()) throw Cancelled();  // Ctrl-C reached the child first
      if (end == 'E') rethrow_kind(error.empty() ? 'X' : error[0], error.empty() ? "" : error.substr(1));
      throw ChildCrashed(library, WIFSIGNALED(st) ? WTERMSIG(st) : 0, WIFEXITED(st) ? WEXITSTATUS(st) : -1, phase, file);
    }
  }
  struct stat sb {};
  if (::fstat(result.fd, &sb) != 0) throw IoError(std::string("cannot read a reader's result: ") + std::strerror(errno));
  out.fd_ = result.fd, result.fd = -1;
  out.size_ = std::uint64_t(sb.st_size);
  return out;
}

std::string ResultReader::get_string() {
  const auto n = get<std::uint64_t>();
  if (n > r_.size_ - at_) throw InvalidData("a reader process handed back a short result");
  std::string s(n, '\0');
  read(s.data(), n);
  return s;
}

void ResultReader::pread_into(char* p, std::size_t bytes) {
  while (bytes > 0) {
    const ssize_t n = ::pread(r_.fd_, p, bytes, off_t(at_));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) throw IoError(std::string("cannot read a reader's result: ") + std::strerror(errno));
    p += n, at_ += std::uint64_t(n), bytes -= std::size_t(n);
  }
}

void ResultReader::read(void* dst, std::size_t bytes) {
  if (bytes > r_.size_ - at_) throw InvalidData("a reader process handed back a short result");
  char* p = static_cast<char*>(dst);
  while (bytes > 0) {
    // The pulled stretch holding the next byte, or the next one after it.
    const PulledRegion* in = nullptr;
    std::uint64_t next = r_.size_;
    for (const PulledRegion& r : r_.pulled_) {
      if (at_ >= r.offset && at_ < r.offset + r.bytes) in = &r;
      else if (r.offset > at_) next = std::min(next, r.offset);
    }
    if (!in || r_.written_back_) {
      const std::size_t k = in ? bytes : std::size_t(std::min<std::uint64_t>(bytes, next - at_));
      pread_into(p, k);
      p += k, bytes -= k;
      continue;
    }
    const std::size_t k = std::size_t(std::min<std::uint64_t>(bytes, in->offset + in->bytes - at_));
    std::size_t done = 0;
    const char* no_pull = std::getenv("VOXRIG_ISOLATE_NO_PULL");  // tests: take the refused path
    while (done < k && !(no_pull && *no_pull == '1')) {
      const iovec local{p + done, k - done};
      const iovec remote{reinterpret_cast<void*>(in->address + (at_ - in->offset) + done), k - done};
      const ssize_t n = ::process_vm_readv(r_.pid_, &local, 1, &remote, 1, 0);
      if (n <= 0) break;
      done += std::size_t(n);
    }
    if (done < k) {
      // The kernel refused (a seccomp filter, Yama's ptrace scope): the bytes through the file.
      if (!r_.write_back()) throw IoError("cannot read a reader's result: the reader process did not hand it over");
      at_ += done, p += done, bytes -= done;
      continue;
    }
    at_ += k, p += k, bytes -= k;
  }
}

}  // namespace voxrig::detail
