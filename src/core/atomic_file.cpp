#include "voxrig/core/atomic_file.hpp"

#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <set>
#include <thread>
#include <mutex>
#include <vector>
#include <fstream>
#include <string>
#include <system_error>

#include "voxrig/core/error.hpp"
#include "voxrig/core/progress.hpp"

namespace fs = std::filesystem;

namespace voxrig {

namespace {
std::atomic<unsigned> g_counter{0};
std::mutex g_inputs_mu;
std::vector<fs::path> g_inputs;
std::atomic<bool> g_protect{false};
std::mutex g_staging_mu;
std::set<fs::path> g_staging;
std::timed_mutex g_commit_mu;  // held while a commit moves files into place

// The PID in ".voxrig-tmp-PID-N" / ".voxrig-frames-PID", or 0.
long staging_pid(const std::string& name) {
  std::string rest;
  if (name.rfind(".voxrig-tmp-", 0) == 0) rest = name.substr(12);
  else if (name.rfind(".voxrig-frames-", 0) == 0) rest = name.substr(15);
  else return 0;
  std::size_t i = 0;
  long pid = 0;
  while (i < rest.size() && i < 10 && rest[i] >= '0' && rest[i] <= '9') pid = pid * 10 + (rest[i++] - '0');
  if (i == 0) return 0;
  if (i < rest.size() && rest[i] != '-') return 0;
  if (name.rfind(".voxrig-frames-", 0) == 0 && i != rest.size()) return 0;
  return pid;
}
}  // namespace

CommitSection::CommitSection() { g_commit_mu.lock(); }
CommitSection::~CommitSection() { g_commit_mu.unlock(); }

void register_staging(const fs::path& folder) {
  std::lock_guard<std::mutex> lock(g_staging_mu);
  g_staging.insert(folder);
}

void unregister_staging(const fs::path& folder) {
  std::lock_guard<std::mutex> lock(g_staging_mu);
  g_staging.erase(folder);
}

void remove_all_staging(int wait_ms) noexcept {
  const bool locked = g_commit_mu.try_lock_for(std::chrono::milliseconds(wait_ms));
  {
    std::lock_guard<std::mutex> lock(g_staging_mu);
    for (const auto& f : g_staging) {
      std::error_code ec;
      fs::remove_all(f, ec);
    }
  }
  (void)locked;  // held on purpose: the process ends next, and no commit may start now
}

int remove_stale_staging(const fs::path& folder) noexcept {
  int removed = 0;
  std::error_code ec;
  for (fs::directory_iterator it(folder.empty() ? fs::path(".") : folder, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    const long pid = staging_pid(name);
    if (pid <= 0 || pid == long(::getpid())) continue;
    if (::kill(pid_t(pid), 0) == 0 || errno != ESRCH) continue;  // alive (or not ours to judge)
    std::error_code rm;
    if (it->is_directory(rm) && fs::remove_all(it->path(), rm) > 0 && !rm) ++removed;
  }
  return removed;
}

void enable_input_protection() { g_protect = true; }

void protect_input(const fs::path& path) {
  if (!g_protect) return;
  std::lock_guard<std::mutex> lock(g_inputs_mu);
  g_inputs.push_back(path);
}

void check_not_input(const fs::path& destination) {
  std::error_code ec;
  if (!fs::exists(destination, ec)) return;
  std::lock_guard<std::mutex> lock(g_inputs_mu);
  for (const auto& in : g_inputs)
    if (fs::equivalent(destination, in, ec) && !ec)
      throw InvalidArgument("refusing to write '" + destination.string() + "': it is an input of this command ('" +
                            in.string() + "')");
}

AtomicOutput::AtomicOutput(const fs::path& destination) : destination_(destination) {
  if (destination.filename().empty())
    throw IoError("output path '" + destination.string() + "' names no file");
  check_not_input(destination);
  fs::path parent = destination.parent_path();
  if (parent.empty()) parent = ".";
  std::error_code ec;
  if (!fs::is_directory(parent, ec))
    throw IoError("cannot write '" + destination.string() + "': folder '" + parent.string() +
                  "' does not exist");
  if (fs::is_directory(destination, ec))
    throw IoError("cannot write '" + destination.string() + "': it is a folder");
  remove_stale_staging(parent);
  staging_ = parent / (".voxrig-tmp-" + std::to_string(::getpid()) + "-" +
                       std::to_string(g_counter.fetch_add(1)));
  if (!fs::create_directory(staging_, ec) || ec)
    throw IoError("cannot write into folder '" + parent.string() + "': " +
                  (ec ? ec.message() : std::string("permission denied")));
  register_staging(staging_);
}

AtomicOutput::~AtomicOutput() {
  std::error_code ec;
  fs::remove_all(staging_, ec);
  unregister_staging(staging_);
}

void AtomicOutput::commit() {
  if (committed_) return;
  const CommitSection section;
  // Ctrl-C came while this output was being written: the earlier output stays (a command that
  // finished its last step a moment after the signal must not replace it either).
  if (stop_requested()) throw Cancelled();
  std::error_code ec;
  fs::path parent = destination_.parent_path();
  if (parent.empty()) parent = ".";
  // Side files first, the main file last, so a reader that sees the main file sees it whole.
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(staging_, ec)) files.push_back(e.path());
  if (ec) throw IoError("cannot list staging folder: " + ec.message());
  const fs::path main = path();
  for (const auto& f : files) {
    if (f == main) continue;
    fs::rename(f, parent / f.filename(), ec);
    if (ec) throw IoError("cannot move '" + f.filename().string() + "' into place: " + ec.message());
  }
  if (!fs::exists(main, ec)) throw IoError("writer produced no file '" + main.filename().string() + "'");
  fs::rename(main, destination_, ec);
  if (ec) throw IoError("cannot write '" + destination_.string() + "': " + ec.message());
  committed_ = true;
}

void write_text_in_place(const fs::path& file, const std::string& text, const fs::path& shown) {
  const std::string name = (shown.empty() ? file : shown).string();
  std::ofstream f(file, std::ios::binary);
  if (!f) throw IoError("cannot open '" + name + "' for writing");
  f.write(text.data(), std::streamsize(text.size()));
  f.flush();
  if (!f) throw IoError("cannot write '" + name + "'");
}

void write_text_file(const fs::path& path, const std::string& text) {
  AtomicOutput out(path);
  write_text_in_place(out.path(), text, path);
  out.commit();
}

}  // namespace voxrig
