#pragma once
// Named wall-clock stage timings, in the order the stages ran (seconds).
#include <chrono>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <nlohmann/json_fwd.hpp>

namespace voxrig {

class Timings {
 public:
  /// Runs f, adds its wall time to `stage` (stages with the same name accumulate), returns f().
  template <class F>
  auto time(const std::string& stage, F&& f) {
    const auto t0 = std::chrono::steady_clock::now();
    if constexpr (std::is_void_v<decltype(f())>) {
      f();
      add(stage, seconds_since(t0));
    } else {
      auto r = f();
      add(stage, seconds_since(t0));
      return r;
    }
  }
  void add(const std::string& stage, double seconds);
  double total() const;
  double get(const std::string& stage) const;  // 0 when absent
  const std::vector<std::pair<std::string, double>>& items() const { return items_; }
  /// {"stage": seconds, ..., "total": seconds}
  nlohmann::json to_json() const;

 private:
  static double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  std::vector<std::pair<std::string, double>> items_;
};

/// Runs f as `stage` of `t` when the caller keeps timings (t may be null).
template <class F>
auto timed(Timings* t, const std::string& stage, F&& f) {
  if (t) return t->time(stage, std::forward<F>(f));
  return f();
}

}  // namespace voxrig
