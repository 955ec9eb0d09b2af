#include "voxrig/core/segment.hpp"

#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <cmath>
#include <type_traits>

#include "voxrig/core/error.hpp"

namespace voxrig {

void SegmentRule::validate() const {
  if (!std::isfinite(value)) throw InvalidArgument("segmentation value must be finite");
}

Mask segment(const AnyGrid& volume, const SegmentRule& rule) {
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
              for (std::size_t i = r.begin(); i < r.end(); ++i) out[i] = double(in[i]) >= v;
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

std::optional<Box3> bounding_box(const Mask& mask) {
  Box3 b{{mask.nx(), mask.ny(), mask.nz()}, {-1, -1, -1}};
  const int nx = mask.nx();
  for (int k = 0; k < mask.nz(); ++k)
    for (int j = 0; j < mask.ny(); ++j) {
      const std::uint8_t* row = &mask(0, j, k);
      int first = -1, last = -1;
      for (int i = 0; i < nx; ++i)
        if (row[i]) {
          first = i;
          break;
        }
      if (first < 0) continue;
      for (int i = nx - 1; i >= first; --i)
        if (row[i]) {
          last = i;
          break;
        }
      b.lo = {std::min(b.lo[0], first), std::min(b.lo[1], j), std::min(b.lo[2], k)};
      b.hi = {std::max(b.hi[0], last), std::max(b.hi[1], j), std::max(b.hi[2], k)};
    }
  if (b.hi[0] < 0) return std::nullopt;
  return b;
}

}  // namespace voxrig
