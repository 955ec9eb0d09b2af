#include "voxrig/core/timings.hpp"

#include <nlohmann/json.hpp>

namespace voxrig {

void Timings::add(const std::string& stage, double s) {
  for (auto& [name, v] : items_)
    if (name == stage) {
      v += s;
      return;
    }
  items_.emplace_back(stage, s);
}

double Timings::total() const {
  double t = 0;
  for (const auto& [name, v] : items_) t += v;
  return t;
}

double Timings::get(const std::string& stage) const {
  for (const auto& [name, v] : items_)
    if (name == stage) return v;
  return 0;
}

nlohmann::json Timings::to_json() const {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [name, v] : items_) j[name] = v;
  j["total"] = total();
  return j;
}

}  // namespace voxrig
