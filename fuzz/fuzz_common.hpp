#pragma once
// Shared by the libFuzzer harnesses: each writes the input bytes to a file (our readers read
// files, as users give them), calls one reader, and accepts only voxrig's typed errors. Anything
// else - a crash, a sanitizer report, another exception type, a hang, memory past the budget -
// is a finding.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "voxrig/core/error.hpp"
#include "voxrig/core/memory.hpp"

namespace voxrig::fuzz {

// A private folder per process, removed at exit.
inline const std::filesystem::path& workdir() {
  static const std::filesystem::path d = [] {
    auto p = std::filesystem::temp_directory_path() / ("voxrig-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(p);
    // Removed when the fuzzer exits (a plain buffer: it outlives every static object).
    static char removed_at_exit[4096];
    std::snprintf(removed_at_exit, sizeof removed_at_exit, "%s", p.c_str());
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(removed_at_exit, ec);
    });
    // Voxel storage is bounded well below libFuzzer's -rss_limit_mb, so a header that claims a
    // huge volume must be refused by the budget, not by the fuzzer's out-of-memory kill.
    set_memory_budget(std::uint64_t(512) << 20);
    return p;
  }();
  return d;
}

inline std::filesystem::path write_input(const std::uint8_t* data, std::size_t size, const std::string& name) {
  const auto p = workdir() / name;
  std::ofstream f(p, std::ios::binary | std::ios::trunc);
  f.write(reinterpret_cast<const char*>(data), std::streamsize(size));
  return p;
}

// Runs `read`; voxrig's own errors are the expected outcome for bad input.
template <class F>
int guarded(F&& read) {
  try {
    read();
  } catch (const voxrig::Error&) {
  }
  return 0;
}

}  // namespace voxrig::fuzz
