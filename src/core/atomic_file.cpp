#include "voxrig/core/atomic_file.hpp"

#include <unistd.h>

#include <atomic>
#include <mutex>
#include <vector>
#include <fstream>
#include <string>
#include <system_error>

#include "voxrig/core/error.hpp"

namespace fs = std::filesystem;

namespace voxrig {

namespace {
std::atomic<unsigned> g_counter{0};
std::mutex g_inputs_mu;
std::vector<fs::path> g_inputs;
std::atomic<bool> g_protect{false};
}  // namespace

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
  staging_ = parent / (".voxrig-tmp-" + std::to_string(::getpid()) + "-" +
                       std::to_string(g_counter.fetch_add(1)));
  if (!fs::create_directory(staging_, ec) || ec)
    throw IoError("cannot write into folder '" + parent.string() + "': " +
                  (ec ? ec.message() : std::string("permission denied")));
}

AtomicOutput::~AtomicOutput() {
  std::error_code ec;
  fs::remove_all(staging_, ec);
}

void AtomicOutput::commit() {
  if (committed_) return;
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

void write_text_file(const fs::path& path, const std::string& text) {
  AtomicOutput out(path);
  {
    std::ofstream f(out.path(), std::ios::binary);
    if (!f) throw IoError("cannot open '" + path.string() + "' for writing");
    f.write(text.data(), std::streamsize(text.size()));
    f.flush();
    if (!f) throw IoError("cannot write '" + path.string() + "'");
  }
  out.commit();
}

}  // namespace voxrig
