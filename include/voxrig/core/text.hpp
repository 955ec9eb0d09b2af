#pragma once
// Small text helpers: counts with their nouns, numbers without "-0" and labels as integers (for
// messages), and Base64 (for data URIs).
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace voxrig {

/// "1 voxel", "0 voxels", "2 voxels": `n` and its noun, plural unless n is 1. `many` is the
/// plural when it is not `one` + "s".
inline std::string counted(std::uint64_t n, std::string_view one, std::string_view many = {}) {
  std::string out = std::to_string(n) + " ";
  if (n == 1) return out.append(one);
  if (!many.empty()) return out.append(many);
  return out.append(one).append("s");
}

/// x, with -0 printed as 0 (a direction cosine of -0.0 is a 0).
inline double no_negative_zero(double x) { return x == 0 ? 0.0 : x; }

/// A label or voxel value as text: an integral value as an integer ("13614400", never
/// "1.36144e+07": a uint32 label map's labels are integers), any other as the shortest form
/// that reads back.
std::string value_text(double v);

/// Base64 of bytes (RFC 4648, with padding).
std::string base64(const std::vector<std::uint8_t>& bytes);

}  // namespace voxrig
