#include "voxrig/core/memory.hpp"

#include <unistd.h>

#include <atomic>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>

namespace voxrig {

namespace {

std::atomic<std::uint64_t> g_budget{0};  // 0: default
std::atomic<std::uint64_t> g_in_use{0};

std::uint64_t physical_ram() {
  const long pages = ::sysconf(_SC_PHYS_PAGES), page = ::sysconf(_SC_PAGE_SIZE);
  return pages > 0 && page > 0 ? std::uint64_t(pages) * std::uint64_t(page) : std::uint64_t(8) << 30;
}

// cgroup v2 (memory.max) or v1 (memory.limit_in_bytes); 0 when there is none.
std::uint64_t cgroup_limit() {
  for (const char* f : {"/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"}) {
    std::ifstream in(f);
    std::string s;
    if (!(in >> s) || s == "max") continue;
    std::uint64_t v = 0;
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (ec == std::errc() && end == s.data() + s.size() && v > 0) return v;
  }
  return 0;
}

}  // namespace

std::uint64_t default_memory_budget() {
  static const std::uint64_t b = [] {
    std::uint64_t ram = physical_ram();
    const std::uint64_t cg = cgroup_limit();
    if (cg > 0 && cg < ram) ram = cg;
    return ram / 10 * 9;
  }();
  return b;
}

std::uint64_t memory_budget() {
  const std::uint64_t b = g_budget.load(std::memory_order_relaxed);
  return b ? b : default_memory_budget();
}

void set_memory_budget(std::uint64_t bytes) { g_budget.store(bytes, std::memory_order_relaxed); }

std::uint64_t memory_in_use() { return g_in_use.load(std::memory_order_relaxed); }

std::string format_bytes(std::uint64_t b) {
  const char* unit[] = {"B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"};
  double v = double(b);
  int u = 0;
  while (v >= 1024 && u < 6) v /= 1024, ++u;
  char buf[32];
  if (u == 0) std::snprintf(buf, sizeof buf, "%llu B", static_cast<unsigned long long>(b));
  else std::snprintf(buf, sizeof buf, v < 10 ? "%.2f %s" : v < 100 ? "%.1f %s" : "%.0f %s", v, unit[u]);
  return buf;
}

std::uint64_t parse_bytes(std::string_view text) {
  std::string s(text);
  const std::string bad = "'" + s + "' is not a size (bytes, or a number with K, M, G or T, e.g. 8G)";
  double v = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || end == s.data() || !std::isfinite(v) || v <= 0) throw InvalidArgument(bad);
  std::string unit(s, std::size_t(end - s.data()));
  for (auto& c : unit) c = char(std::toupper(static_cast<unsigned char>(c)));
  if (unit.ends_with("IB")) unit.erase(unit.size() - 2);
  else if (unit.size() == 2 && unit.back() == 'B') unit.pop_back();
  double scale = 1;
  if (unit.empty() || unit == "B") scale = 1;
  else if (unit == "K") scale = 1024.0;
  else if (unit == "M") scale = 1024.0 * 1024;
  else if (unit == "G") scale = 1024.0 * 1024 * 1024;
  else if (unit == "T") scale = 1024.0 * 1024 * 1024 * 1024;
  else throw InvalidArgument(bad);
  const double bytes = v * scale;
  if (bytes >= 1.8e19) throw InvalidArgument(bad);
  return std::uint64_t(bytes);
}

std::uint64_t checked_mul(std::uint64_t a, std::uint64_t b, std::string_view what) {
  std::uint64_t r = 0;
  if (__builtin_mul_overflow(a, b, &r)) throw InvalidData(std::string(what) + ": the size overflows 64 bits");
  return r;
}

std::uint64_t grid_bytes(std::int64_t nx, std::int64_t ny, std::int64_t nz, std::uint64_t elem) {
  if (nx < 0 || ny < 0 || nz < 0) throw InvalidData("a grid size is negative");
  const char* what = "a grid";
  return checked_mul(checked_mul(checked_mul(std::uint64_t(nx), std::uint64_t(ny), what), std::uint64_t(nz), what), elem, what);
}

void check_memory(std::uint64_t bytes, std::string_view what) {
  const std::uint64_t budget = memory_budget(), used = memory_in_use();
  if (bytes <= budget && used <= budget - bytes) return;
  std::string msg = std::string(what) + " needs " + format_bytes(bytes);
  if (used > 0) msg += " (with " + format_bytes(used) + " already held)";
  msg += ", over the memory budget of " + format_bytes(budget) + " (--max-memory)";
  throw OverBudget(msg);
}

namespace detail {

void reserve_voxel_bytes(std::uint64_t bytes) {
  const std::uint64_t budget = memory_budget();
  std::uint64_t used = g_in_use.load(std::memory_order_relaxed);
  do {
    if (bytes > budget || used > budget - bytes) check_memory(bytes, "voxel storage");  // throws
  } while (!g_in_use.compare_exchange_weak(used, used + bytes, std::memory_order_relaxed));
}

void release_voxel_bytes(std::uint64_t bytes) noexcept { g_in_use.fetch_sub(bytes, std::memory_order_relaxed); }

}  // namespace detail

}  // namespace voxrig
