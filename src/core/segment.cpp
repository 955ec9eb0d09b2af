#include "voxrig/core/segment.hpp"
#include "voxrig/core/text.hpp"

#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <array>
#include <set>
#include <sstream>
#include <string>
#include <type_traits>
#include <unordered_map>
#include <utility>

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
    const auto labels = label_counts(volume);
    if (!labels) throw InvalidData("label " + value_text(rule.value) + " is not in the volume (it is not a label map: a float volume, or over 100000 distinct values)");
    throw InvalidData("label " + value_text(rule.value) + " is not in the volume; it holds " + describe_labels(*labels) +
                      " (voxrig info lists them with their voxel counts)");
  }
  return m;
}

std::optional<std::vector<LabelCount>> label_counts(const AnyGrid& volume, std::size_t max_labels) {
  return std::visit(
      [&](const auto& g) -> std::optional<std::vector<LabelCount>> {
        using T = typename std::decay_t<decltype(g)>::value_type;
        std::vector<LabelCount> out;
        if constexpr (std::is_floating_point_v<T>) {
          return std::nullopt;
        } else if constexpr (sizeof(T) <= 2) {
          constexpr long lo = long(std::numeric_limits<T>::min());
          std::vector<std::uint64_t> table(std::size_t(long(std::numeric_limits<T>::max()) - lo + 1), 0);
          const T* d = g.data();
          for (std::size_t i = 0, n = g.size(); i < n; ++i) ++table[std::size_t(long(d[i]) - lo)];
          for (std::size_t i = 0; i < table.size(); ++i)
            if (table[i]) out.push_back({double(long(i) + lo), table[i]});
          if (out.size() > max_labels) return std::nullopt;
        } else {
          std::unordered_map<T, std::uint64_t> counts;
          const T* d = g.data();
          for (std::size_t i = 0, n = g.size(); i < n; ++i)
            if (++counts[d[i]] == 1 && counts.size() > max_labels) return std::nullopt;
          for (const auto& [v, c] : counts) out.push_back({double(v), c});
          std::sort(out.begin(), out.end(), [](const LabelCount& a, const LabelCount& b) { return a.label < b.label; });
        }
        return out;
      },
      volume);
}

std::string describe_labels(const std::vector<LabelCount>& labels, std::size_t shown) {
  if (labels.empty()) return "no labels";
  std::string s = std::to_string(labels.size()) + (labels.size() == 1 ? " label" : " labels");
  if (labels.size() > 1) s += " from " + value_text(labels.front().label) + " to " + value_text(labels.back().label);
  s += ": ";
  const std::size_t head = labels.size() <= shown ? labels.size() : shown - shown / 3, tail = labels.size() <= shown ? 0 : shown / 3;
  for (std::size_t i = 0; i < head; ++i) s += (i ? ", " : "") + value_text(labels[i].label);
  if (tail) {
    s += ", ...";
    for (std::size_t i = labels.size() - tail; i < labels.size(); ++i) s += ", " + value_text(labels[i].label);
  }
  return s;
}

namespace {

// The rule on one run of voxels, out[i] = rule(in[i]); out may be in itself (in-place masks of
// uint8 volumes). For integer voxels the double comparisons become exact integer ones (every
// value of a voxel type up to 32 bits is exact in double): x >= T is x >= ceil(T), x == L is
// false unless L is an integer of the type's range. Plain loops, so the compiler vectorises them.
template <class T>
void apply_rule(const T* in, std::uint8_t* out, std::size_t n, const SegmentRule& rule) {
  const double v = rule.value;
  if constexpr (std::is_integral_v<T>) {
    constexpr double lo = double(std::numeric_limits<T>::min()), hi = double(std::numeric_limits<T>::max());
    switch (rule.mode) {
      case SegmentRule::Mode::positive:
        for (std::size_t i = 0; i < n; ++i) out[i] = std::uint8_t(in[i] > T(0));
        return;
      case SegmentRule::Mode::threshold: {
        const double c = std::ceil(v);
        if (c > hi) {
          std::memset(out, 0, n);
          return;
        }
        const T t = c <= lo ? std::numeric_limits<T>::min() : T(c);
        for (std::size_t i = 0; i < n; ++i) out[i] = std::uint8_t(in[i] >= t);
        return;
      }
      case SegmentRule::Mode::label: {
        if (v != std::floor(v) || v < lo || v > hi) {
          std::memset(out, 0, n);
          return;
        }
        const T l = T(v);
        for (std::size_t i = 0; i < n; ++i) out[i] = std::uint8_t(in[i] == l);
        return;
      }
    }
  } else {
    switch (rule.mode) {
      case SegmentRule::Mode::positive:
        for (std::size_t i = 0; i < n; ++i) out[i] = std::uint8_t(in[i] > T(0));
        return;
      case SegmentRule::Mode::threshold:
        // Non-finite samples are background under a threshold (+inf included).
        for (std::size_t i = 0; i < n; ++i) {
          const double x = double(in[i]);
          out[i] = std::uint8_t(x >= v && x < std::numeric_limits<double>::infinity());
        }
        return;
      case SegmentRule::Mode::label:
        for (std::size_t i = 0; i < n; ++i) out[i] = std::uint8_t(double(in[i]) == v);
        return;
    }
  }
}

template <class T>
void apply_rule_parallel(const T* in, std::uint8_t* out, std::size_t n, const SegmentRule& rule) {
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1 << 18),
                    [&](auto r) { apply_rule(in + r.begin(), out + r.begin(), r.size(), rule); });
}

}  // namespace

Mask segment_values(const AnyGrid& volume, const SegmentRule& rule) {
  rule.validate();
  return std::visit(
      [&](const auto& g) {
        Mask m(g.geometry(), Mask::Uninitialized{});  // every voxel is written
        apply_rule_parallel(g.data(), m.data(), g.size(), rule);
        return m;
      },
      volume);
}

Mask segment(AnyGrid&& volume, const SegmentRule& rule) {
  if (auto* u8 = std::get_if<Grid<std::uint8_t>>(&volume); u8 && rule.mode != SegmentRule::Mode::label) {
    // A uint8 volume under a positive or threshold rule becomes its own mask: no second buffer.
    // (A label's checks read the volume again, so labels take the copying path.)
    rule.validate();
    Mask m = std::move(*u8);
    volume = AnyGrid{};
    apply_rule_parallel(m.data(), m.data(), m.size(), rule);
    return m;
  }
  Mask m = segment(std::as_const(volume), rule);
  volume = AnyGrid{};  // released before the caller's next allocation
  return m;
}

ComponentMap::ComponentMap(const Mask& mask, int connectivity) : ny_(mask.ny()) {
  if (connectivity != 26 && connectivity != 6) throw InvalidArgument("connectivity must be 6 or 26");
  const int nx = mask.nx(), ny = mask.ny(), nz = mask.nz();
  row_start_.assign(std::size_t(ny) * std::size_t(nz) + 1, 0);
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j) {
      row_start_[std::size_t(j) + std::size_t(ny) * std::size_t(k)] = runs_.size();
      const std::uint8_t* r = &mask(0, j, k);
      for (int i = 0; i < nx;) {
        if (!r[i]) {
          ++i;
          continue;
        }
        int e = i;
        while (e < nx && r[e]) ++e;
        runs_.push_back({i, e});
        i = e;
      }
    }
  row_start_.back() = runs_.size();
  std::vector<std::size_t> parent(runs_.size());
  for (std::size_t i = 0; i < parent.size(); ++i) parent[i] = i;
  auto find = [&](std::size_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  auto unite = [&](std::size_t a, std::size_t b) {
    a = find(a), b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  };
  const int reach = connectivity == 26 ? 1 : 0;  // diagonal overlap allowed along x
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j) {
      const std::size_t row = std::size_t(j) + std::size_t(ny) * std::size_t(k);
      // Earlier neighbour rows: (j-1, k), and with 26-connectivity (j-1..j+1, k-1); with 6 only (j, k-1).
      const std::array<std::array<int, 2>, 4> rows26 = {{{j - 1, k}, {j - 1, k - 1}, {j, k - 1}, {j + 1, k - 1}}};
      for (std::size_t q = 0; q < 4; ++q) {
        const int jj = rows26[q][0], kk = rows26[q][1];
        if (connectivity == 6 && !(q == 0 || q == 2)) continue;
        if (jj < 0 || kk < 0 || jj >= ny) continue;
        const std::size_t other = std::size_t(jj) + std::size_t(ny) * std::size_t(kk);
        std::size_t a = row_start_[row], b = row_start_[other];
        const std::size_t a_end = row_start_[row + 1], b_end = row_start_[other + 1];
        while (a < a_end && b < b_end) {
          // Runs touch when they overlap, or (26) meet at a corner.
          if (runs_[a].b < runs_[b].e + reach && runs_[b].b < runs_[a].e + reach) unite(a, b);
          if (runs_[a].e < runs_[b].e) ++a;
          else ++b;
        }
      }
    }
  // Labels 0, 1, 2, ... in order of each component's first run (raster order).
  label_.assign(runs_.size(), 0);
  std::vector<std::size_t> id(runs_.size(), SIZE_MAX);
  for (std::size_t r = 0; r < runs_.size(); ++r) {
    const std::size_t root = find(r);
    if (id[root] == SIZE_MAX) id[root] = count_++;
    label_[r] = id[root];
  }
}

std::optional<std::size_t> ComponentMap::label(const Index3& v) const {
  if (v[1] < 0 || v[2] < 0 || v[1] >= ny_) return std::nullopt;
  const std::size_t row = std::size_t(v[1]) + std::size_t(ny_) * std::size_t(v[2]);
  if (row + 1 >= row_start_.size()) return std::nullopt;
  const auto b = runs_.begin() + std::ptrdiff_t(row_start_[row]), e = runs_.begin() + std::ptrdiff_t(row_start_[row + 1]);
  const auto it = std::upper_bound(b, e, v[0], [](int x, const Run& r) { return x < r.e; });
  if (it == e || v[0] < it->b) return std::nullopt;
  return label_[std::size_t(it - runs_.begin())];
}

std::size_t count_components(const Mask& mask, int connectivity) { return ComponentMap(mask, connectivity).count(); }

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
