#pragma once
#include <stdexcept>
// Checked reads from JSON documents: every failure is an InvalidData naming the source file and
// the place ("anim.json: keyframes[2].time: expected a number").
#include <array>
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>

#include "voxrig/core/error.hpp"

namespace voxrig::json_util {

using nlohmann::json;

[[noreturn]] inline void bad(const std::string& src, const std::string& where, const std::string& what) {
  throw InvalidData(src + ": " + where + ": " + what);
}

inline std::string join(const std::string& where, const std::string& key) {
  return where.empty() ? key : where + "." + key;
}

inline const json& field(const json& o, const char* key, const std::string& src, const std::string& where) {
  if (!o.is_object()) bad(src, where.empty() ? "top level" : where, "expected an object");
  auto it = o.find(key);
  if (it == o.end()) bad(src, join(where, key), "missing");
  return *it;
}

inline const json* optional_field(const json& o, const char* key) {
  if (!o.is_object()) return nullptr;
  auto it = o.find(key);
  return it == o.end() || it->is_null() ? nullptr : &*it;
}

inline double number(const json& v, const std::string& src, const std::string& where) {
  if (!v.is_number()) bad(src, where, "expected a number");
  const double d = v.get<double>();
  if (!std::isfinite(d)) bad(src, where, "not a finite number");
  return d;
}

inline long long integer(const json& v, const std::string& src, const std::string& where) {
  if (!v.is_number_integer()) bad(src, where, "expected an integer");
  // An unsigned value above the signed range would wrap (2^64 - 1 read as -1).
  if (v.is_number_unsigned() && v.get<unsigned long long>() > 9223372036854775807ULL)
    bad(src, where, "integer out of range");
  return v.get<long long>();
}

inline bool boolean(const json& v, const std::string& src, const std::string& where) {
  if (!v.is_boolean()) bad(src, where, "expected true or false");
  return v.get<bool>();
}

template <std::size_t N>
std::array<double, N> numbers(const json& v, const std::string& src, const std::string& where) {
  if (!v.is_array() || v.size() != N) bad(src, where, "expected " + std::to_string(N) + " numbers");
  std::array<double, N> a{};
  for (std::size_t i = 0; i < N; ++i) a[i] = number(v[i], src, where + "[" + std::to_string(i) + "]");
  return a;
}

/// JSON nested deeper than this is refused before it is built: no document voxrig reads needs
/// more than a handful of levels, and 100,000 nested brackets (200 KB) overflowed the stack of the
/// code that walks a document.
constexpr int kMaxJsonDepth = 256;

/// Thrown by parse_depth_limited() for JSON nested deeper than kMaxJsonDepth.
struct TooDeep : std::runtime_error {
  TooDeep() : std::runtime_error("nested deeper than " + std::to_string(kMaxJsonDepth) + " levels") {}
};

/// json::parse with the nesting limit; throws json::exception for malformed text, TooDeep.
inline json parse_depth_limited(const std::string& text) {
  const json::parser_callback_t limit = [](int depth, json::parse_event_t, json&) {
    if (depth > kMaxJsonDepth) throw TooDeep();
    return true;
  };
  return json::parse(text, limit);
}

/// Parses a whole file as JSON; IoError when unreadable, InvalidData with the byte when malformed.
json parse_file(const std::string& path);
/// Parses JSON text; malformed text is an InvalidData naming `path` and the byte.
json parse_text(const std::string& text, const std::string& path);

}  // namespace voxrig::json_util
