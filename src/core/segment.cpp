#include "voxrig/core/segment.hpp"

#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <set>
#include <sstream>
#include <string>
#include <type_traits>

#include "voxrig/core/error.hpp"

namespace voxrig {

void SegmentRule::validate() const {
  if (!std::isfinite(value)) throw InvalidArgument("segmentation value must be finite");
}

NonFinite non_finite(const AnyGrid& volume) {
  return std::visit(
      [](const auto& g) {
        using T = typename std::decay_t<decltype(g)>::value_type;
        NonFinite r;
        if constexpr (std::is_floating_point_v<T>) {
          const T* in = g.data();
          r.count = tbb::parallel_reduce(
              tbb::blocked_range<std::size_t>(0, g.size(), 1 << 16), std::size_t(0),
              [&](auto rg, std::size_t acc) {
                for (std::size_t i = rg.begin(); i < rg.end(); ++i) acc += !std::isfinite(in[i]);
                return acc;
              },
              [](std::size_t a, std::size_t b) { return a + b; });
          if (r.count) {
            std::size_t i = 0;
            while (std::isfinite(in[i])) ++i;
            const std::size_t nx = std::size_t(g.nx()), ny = std::size_t(g.ny());
            r.first = {int(i % nx), int((i / nx) % ny), int(i / (nx * ny))};
          }
        }
        return r;
      },
      volume);
}

namespace {
std::string num(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}
}  // namespace

Mask segment(const AnyGrid& volume, const SegmentRule& rule) {
  rule.validate();
  if (rule.mode != SegmentRule::Mode::threshold) {
    const NonFinite nf = non_finite(volume);
    if (nf.count)
      throw InvalidData(std::to_string(nf.count) + " voxel(s) hold NaN or infinite values (the first at (" +
                        std::to_string(nf.first[0]) + ", " + std::to_string(nf.first[1]) + ", " +
                        std::to_string(nf.first[2]) + ")); use --threshold T to make them background");
  }
  Mask m = segment_values(volume, rule);
  if (rule.mode == SegmentRule::Mode::label && count_nonzero(m) == 0) {
    // Which labels there are, up to ten, in increasing order.
    std::set<double> labels;
    std::visit(
        [&](const auto& g) {
          for (auto v : g.values()) {
            if (labels.size() > 10) break;
            labels.insert(double(v));
          }
        },
        volume);
    std::string list;
    int n = 0;
    for (double l : labels) {
      if (n++ == 10) {
        list += ", ...";
        break;
      }
      list += (n > 1 ? ", " : "") + num(l);
    }
    throw InvalidData("label " + num(rule.value) + " is not in the volume; it holds " + list);
  }
  return m;
}

Mask segment_values(const AnyGrid& volume, const SegmentRule& rule) {
  rule.validate();
  return std::visit(
      [&](const auto& g) {
        using T = typename std::decay_t<decltype(g)>::value_type;
        Mask m(g.geometry());
        const T* in = g.data();
        std::uint8_t* out = m.data();
        const double v = rule.value;
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, g.size(), 1 << 16), [&](auto r) {
          switch (rule.mode) {
            case SegmentRule::Mode::positive:
              for (std::size_t i = r.begin(); i < r.end(); ++i) out[i] = in[i] > T(0);
              break;
            case SegmentRule::Mode::threshold:
              // Non-finite samples are background under a threshold (+inf included).
              for (std::size_t i = r.begin(); i < r.end(); ++i) {
                const double x = double(in[i]);
                out[i] = x >= v && x < std::numeric_limits<double>::infinity();
              }
              break;
            case SegmentRule::Mode::label:
              for (std::size_t i = r.begin(); i < r.end(); ++i) out[i] = double(in[i]) == v;
              break;
          }
        });
        return m;
      },
      volume);
}

std::size_t count_nonzero(const Mask& mask) {
  const std::uint8_t* d = mask.data();
  return tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, mask.size(), 1 << 18), std::size_t(0),
      [&](auto r, std::size_t acc) {
        for (std::size_t i = r.begin(); i < r.end(); ++i) acc += d[i] != 0;
        return acc;
      },
      [](std::size_t a, std::size_t b) { return a + b; });
}

int first_nonzero(const std::uint8_t* p, int n) {
  int i = 0;
  for (; i + 8 <= n; i += 8) {
    std::uint64_t w;
    std::memcpy(&w, p + i, 8);
    if (w) break;
  }
  while (i < n && !p[i]) ++i;
  return i;
}

int last_nonzero(const std::uint8_t* p, int n) {
  int i = n;
  for (; i - 8 >= 0; i -= 8) {
    std::uint64_t w;
    std::memcpy(&w, p + i - 8, 8);
    if (w) break;
  }
  while (i > 0 && !p[i - 1]) --i;
  return i - 1;
}

std::optional<Box3> bounding_box(const Mask& mask) {
  Box3 b{{mask.nx(), mask.ny(), mask.nz()}, {-1, -1, -1}};
  const int nx = mask.nx();
  for (int k = 0; k < mask.nz(); ++k)
    for (int j = 0; j < mask.ny(); ++j) {
      const std::uint8_t* row = &mask(0, j, k);
      const int first = first_nonzero(row, nx);
      if (first == nx) continue;
      const int last = last_nonzero(row, nx);
      b.lo = {std::min(b.lo[0], first), std::min(b.lo[1], j), std::min(b.lo[2], k)};
      b.hi = {std::max(b.hi[0], last), std::max(b.hi[1], j), std::max(b.hi[2], k)};
    }
  if (b.hi[0] < 0) return std::nullopt;
  return b;
}

}  // namespace voxrig
