#include "voxrig/skeleton/thinness.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <climits>
#include <cmath>
#include <sstream>
#include <string>
#include <tuple>
#include <type_traits>
#include <unordered_map>
#include <utility>
#include <vector>

#include "voxrig/core/error.hpp"
#include "voxrig/core/segment.hpp"

namespace voxrig {

void SkeletonOptions::validate() const {
  if (thinness && (!std::isfinite(*thinness) || *thinness < 0))
    throw InvalidArgument("thinness " + std::to_string(*thinness) + " must be a finite number >= 0");
}

ResolvedSkeleton SkeletonOptions::resolve(const Geometry& grid) const { return resolve(Metric::for_grid(metric, grid)); }

ResolvedSkeleton SkeletonOptions::resolve(const Metric& m) const {
  validate();
  const double tp = thinness ? *thinness : m.default_thinness();
  const double bound = m.max_thinness();
  if (tp >= bound) {
    if (m.kind == MetricKind::chamfer && m.weights.is345())
      throw InvalidArgument("thinness " + std::to_string(tp) +
                            " is outside [0, 106/26 = 4.0769): TP >= 106/26 leaves no skeleton");
    std::ostringstream os;
    os << "thinness " << tp << " is outside [0, " << bound << ") " << (m.kind == MetricKind::euclidean ? "mm" : "chamfer units")
       << ": TP >= the mean length of the 26 neighbour steps (" << bound << ") leaves no skeleton";
    throw InvalidArgument(os.str());
  }
  return ResolvedSkeleton(m, tp, lossless, method);
}

Metric metric_of(const ChamferField& f) {
  Metric m;
  m.kind = MetricKind::chamfer;
  m.weights = f.weights;
  return m;
}

Metric metric_of(const EuclideanField& f) { return Metric::for_grid(MetricKind::euclidean, f.grid); }

namespace {

// The 26 neighbour offsets in raster order, as (dx, dy, dz).
struct Neighbours {
  int d[26][3];
  Neighbours() {
    int n = 0;
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx)
          if (dx || dy || dz) d[n][0] = dx, d[n][1] = dy, d[n][2] = dz, ++n;
  }
};
const Neighbours kN;

// The one thinness score: 26 * value(centre) minus the sum of the 26 neighbours, over three
// slices s[0..2] (z-1, z, z+1) of a box X wide, at row offset `o` = x + X*y.
template <class T>
auto score_at(const T* const s[3], std::size_t o, std::size_t X) {
  using A = std::conditional_t<std::is_integral_v<T>, int, double>;
  A sum = 0;
  for (int dz = 0; dz < 3; ++dz)
    for (int dy = -1; dy <= 1; ++dy) {
      const T* r = s[dz] + std::ptrdiff_t(o) + std::ptrdiff_t(dy) * std::ptrdiff_t(X);
      sum += A(r[-1]) + A(r[0]) + A(r[1]);
    }
  return A(27) * A(s[1][o]) - sum;
}

// Local CMB test on the <3,4,5> stored box (x,y,z stored coordinates, interior).
bool cmb345_at(const ChamferField& f, int x, int y, int z) {
  const std::uint16_t* d = f.d.data();
  const std::size_t p = f.index(x, y, z);
  const int dp = d[p];
  const int base = dp == 3 ? 1 : dp;  // Remy & Thiel: radius 3 is equivalent to radius 1
  for (const auto& n : kN.d) {
    const int l1 = std::abs(n[0]) + std::abs(n[1]) + std::abs(n[2]);
    if (d[f.index(x + n[0], y + n[1], z + n[2])] >= base + 2 + l1) return false;
  }
  return true;
}

// Any chamfer mask: p's strict ball holds the offsets of cost <= r_eff(DT(p)); it lies inside a
// neighbour q's when r_eff + N(q - p) < DT(q).
struct ChamferCmb {
  const ChamferField& f;
  ChamferDistanceTable table;
  int exact_below = 0;  // largest_below(r) is exact for r <= this
  explicit ChamferCmb(const ChamferField& field) : f(field) {
    Index3 ext;
    exact_below = 1 << 30;
    for (int a = 0; a < 3; ++a) {
      const int w = f.weights(a == 0, a == 1, a == 2);
      ext[a] = std::max(2, 64 / w + 1);
      exact_below = std::min(exact_below, w * (ext[a] + 1));
    }
    table = ChamferDistanceTable(f.weights, ext);
  }
  int r_eff(int r) const { return r <= exact_below ? table.largest_below(r) : r - 1; }
  bool operator()(int x, int y, int z) const {
    const std::uint16_t* d = f.d.data();
    const int re = r_eff(d[f.index(x, y, z)]);
    for (const auto& n : kN.d)
      if (d[f.index(x + n[0], y + n[1], z + n[2])] > re + table(n[0], n[1], n[2])) return false;
    return true;
  }
};

struct SliceResult {
  std::vector<SkeletalVoxel> voxels;
  std::size_t objects = 0, tp = 0, cmb = 0;
};

// Scans slice z of a box (three slices of values given) for skeletal voxels.
template <class T, class Cmb>
void scan_slice(const T* const s[3], const Index3& dims, const Index3& offset, int z, double limit, bool lossless,
                const Cmb& cmb_test, SliceResult& out) {
  const int X = dims[0], Y = dims[1];
  // Dense rows of integer fields: the 27-voxel sums of the row's object span, separably (nine
  // contiguous column loads, then a 3-wide sum), and the scores, the object count and the
  // test against the limit in one branch-free pass over the span, which vectorises; only the
  // rare voxels that pass are visited again. The same integers as score_at, and for an integer
  // score, score > limit exactly when score > floor(limit). Real fields keep score_at's order
  // of additions, which the scores' rounding depends on.
  thread_local std::vector<int> column_tls, score_tls;
  std::vector<int>& column = column_tls;  // one TLS look-up a slice, not one a row
  std::vector<int>& score = score_tls;
  [[maybe_unused]] const bool none_pass = !(limit < 2147483647.0);  // NaN too: nothing is above it
  [[maybe_unused]] const int int_limit = none_pass ? 0 : limit < -2147483648.0 ? INT_MIN : int(std::floor(limit));
  if constexpr (std::is_integral_v<T>) column.resize(std::size_t(X)), score.resize(std::size_t(X));
  std::size_t objects = 0, tps = 0, cmbs = 0;
  for (int y = 1; y < Y - 1; ++y) {
    const T* c = s[1] + std::size_t(y) * X;
    int first = X, last = 0, count = 0;
    if constexpr (std::is_integral_v<T>) {  // the span by bytes, eight at a time; then a branch-free count
      const auto* bytes = reinterpret_cast<const std::uint8_t*>(c + 1);
      const int n = (X - 2) * int(sizeof(T));
      const int lo = first_nonzero(bytes, n);
      if (lo == n) continue;
      first = 1 + lo / int(sizeof(T)), last = 1 + last_nonzero(bytes, n) / int(sizeof(T));
      for (int x = first; x <= last; ++x) count += c[x] != 0;
    } else {
      for (int x = 1; x < X - 1; ++x)
        if (c[x] != 0) first = std::min(first, x), last = x, ++count;
      if (count == 0) continue;
    }
    objects += std::size_t(count);
    auto keep = [&](int x, double sc, bool tp, bool cmb) {
      tps += tp;
      cmbs += cmb;
      if (tp || cmb) out.voxels.push_back({{x + offset[0], y + offset[1], z + offset[2]}, double(c[x]), sc, cmb});
    };
    if constexpr (std::is_integral_v<T>) {
      // Dense rows only: a sparse one costs less by score_at's 27 loads a voxel.
      if (3 * count >= last - first + 3) {
        const std::size_t row = std::size_t(y) * std::size_t(X);
        const T* r[9];
        for (int dz = 0; dz < 3; ++dz)
          for (int dy = -1; dy <= 1; ++dy) r[dz * 3 + dy + 1] = s[dz] + row + std::ptrdiff_t(dy) * std::ptrdiff_t(X);
        int* col = column.data();
        int* sc = score.data();
        for (int x = first - 1; x <= last + 1; ++x)
          col[x] = int(r[0][x]) + int(r[1][x]) + int(r[2][x]) + int(r[3][x]) + int(r[4][x]) + int(r[5][x]) + int(r[6][x]) +
                   int(r[7][x]) + int(r[8][x]);
        int passing = 0;
        for (int x = first; x <= last; ++x) {
          sc[x] = 27 * int(c[x]) - (col[x - 1] + col[x] + col[x + 1]);
          passing += (c[x] != 0) & (sc[x] > int_limit);
        }
        if (none_pass) passing = 0;
        if (passing == 0 && !lossless) continue;
        for (int x = first; x <= last; ++x) {
          if (c[x] == 0) continue;
          const bool tp = !none_pass && sc[x] > int_limit;
          keep(x, double(sc[x]), tp, lossless && cmb_test(s, std::size_t(x) + row, std::size_t(X), x, y, z));
        }
        continue;
      }
    }
    for (int x = first; x <= last; ++x) {
      if (c[x] == 0) continue;
      const std::size_t o = std::size_t(x) + std::size_t(y) * X;
      const auto sc = score_at(s, o, std::size_t(X));
      keep(x, double(sc), double(sc) > limit, lossless && cmb_test(s, o, std::size_t(X), x, y, z));
    }
  }
  out.objects += objects;
  out.tp += tps;
  out.cmb += cmbs;
}

Skeleton gather(Skeleton s, std::vector<SliceResult>& per_slice) {
  std::size_t total = 0;
  for (auto& r : per_slice) {
    total += r.voxels.size();
    s.object_voxels += r.objects;
    s.thinness_voxels += r.tp;
    s.cmb_voxels += r.cmb;
  }
  s.voxels.reserve(total);
  for (auto& r : per_slice) s.voxels.insert(s.voxels.end(), r.voxels.begin(), r.voxels.end());
  return s;
}

// Adds the centres a lossless safety net found (counted as maximal balls), in raster order, once.
void add_centres(Skeleton& s, std::vector<SkeletalVoxel> added) {
  if (added.empty()) return;
  s.cmb_voxels += added.size();
  s.voxels.insert(s.voxels.end(), added.begin(), added.end());
  std::sort(s.voxels.begin(), s.voxels.end(), [](const SkeletalVoxel& a, const SkeletalVoxel& b) {
    return std::tie(a.voxel[2], a.voxel[1], a.voxel[0]) < std::tie(b.voxel[2], b.voxel[1], b.voxel[0]);
  });
  s.voxels.erase(std::unique(s.voxels.begin(), s.voxels.end(),
                             [](const SkeletalVoxel& a, const SkeletalVoxel& b) { return a.voxel == b.voxel; }),
                 s.voxels.end());
}

// The skeletal voxel of the Euclidean field's box voxel (x, y, z) that a safety net adds: its
// ball radius and its thinness score.
SkeletalVoxel euclidean_centre(const EuclideanField& f, int x, int y, int z) {
  double sum = 0;
  for (const auto& n : kN.d) sum += std::sqrt(f.d2[f.index(x + n[0], y + n[1], z + n[2])]);
  const double d2 = f.d2[f.index(x, y, z)];
  return SkeletalVoxel{{x + f.offset[0], y + f.offset[1], z + f.offset[2]}, euclidean_radius(d2), 26 * std::sqrt(d2) - sum, true};
}

// Lossless safety net for metrics without a proven local test: fill the kept balls over the box
// and add every object voxel they miss. `inside(c, q_offset)` is the metric's strict ball test
// for the ball of kept voxel c; `ext(c)` its half-extent per axis.
template <class IsObject, class Inside, class Ext, class Make>
void cover_missing(Skeleton& s, const Index3& dims, const Index3& offset, const IsObject& is_object,
                   const Inside& inside, const Ext& ext, const Make& make, Progress& progress) {
  const int X = dims[0], Y = dims[1], Z = dims[2];
  std::vector<std::uint8_t> covered(std::size_t(X) * std::size_t(Y) * std::size_t(Z), 0);
  struct Box {
    int lo[3], hi[3];
  };
  std::vector<Box> boxes(s.voxels.size());
  std::vector<std::size_t> order(s.voxels.size());
  for (std::size_t n = 0; n < s.voxels.size(); ++n) {
    const auto e = ext(s.voxels[n]);
    for (int a = 0; a < 3; ++a) {
      const int c = s.voxels[n].voxel[std::size_t(a)] - offset[std::size_t(a)];
      boxes[n].lo[a] = std::max(1, c - e[std::size_t(a)]);
      boxes[n].hi[a] = std::min(dims[std::size_t(a)] - 2, c + e[std::size_t(a)]);
    }
    order[n] = n;
  }
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return boxes[a].lo[2] < boxes[b].lo[2] || (boxes[a].lo[2] == boxes[b].lo[2] && a < b);
  });
  const int slab = 4;
  tbb::parallel_for(tbb::blocked_range<int>(0, (Z + slab - 1) / slab), [&](const auto& r) {
    progress.check();
    for (int sl = r.begin(); sl < r.end(); ++sl) {
      const int za = sl * slab, zb = std::min(Z - 1, za + slab - 1);
      for (std::size_t n : order) {
        const Box& b = boxes[n];
        if (b.lo[2] > zb) break;
        if (b.hi[2] < za) continue;
        const Index3& c = s.voxels[n].voxel;
        for (int z = std::max(za, b.lo[2]); z <= std::min(zb, b.hi[2]); ++z)
          for (int y = b.lo[1]; y <= b.hi[1]; ++y)
            for (int x = b.lo[0]; x <= b.hi[0]; ++x) {
              std::uint8_t& cv = covered[std::size_t(x) + std::size_t(X) * (std::size_t(y) + std::size_t(Y) * z)];
              if (!cv && inside(s.voxels[n], x + offset[0] - c[0], y + offset[1] - c[1], z + offset[2] - c[2])) cv = 1;
            }
      }
    }
  });
  std::vector<SkeletalVoxel> added;
  for (int z = 1; z < Z - 1; ++z)
    for (int y = 1; y < Y - 1; ++y)
      for (int x = 1; x < X - 1; ++x) {
        const std::size_t i = std::size_t(x) + std::size_t(X) * (std::size_t(y) + std::size_t(Y) * z);
        if (!covered[i] && is_object(i)) added.push_back(make(x, y, z));
      }
  add_centres(s, std::move(added));
}

// The Euclidean lossless safety net without filling any ball. The medial axis names, for every
// object voxel x, the centre w(x) whose power wins at x; that centre is kept, so x is covered
// when w(x)'s strict ball holds it, which is the case for all but the rare voxels where the ball
// radius (the largest double r with r*r <= d2) falls just short of the power test. Those few are
// tested against every kept ball whose box holds them, exactly as cover_missing() would test
// them, so the centres added are the same, in O(N + rare * kept) instead of the sum of the kept
// balls' volumes (which was seconds on fat objects).
void cover_missing_euclidean(Skeleton& s, const EuclideanField& f, const std::vector<std::uint32_t>& winner,
                             Progress& progress) {
  const int X = f.dims[0], Y = f.dims[1], Z = f.dims[2];
  auto box_index = [&](const Index3& v) {
    return f.index(v[0] - f.offset[0], v[1] - f.offset[1], v[2] - f.offset[2]);
  };
  std::unordered_map<std::size_t, std::uint32_t> kept;  // box index -> index into s.voxels
  kept.reserve(s.voxels.size() * 2);
  for (std::size_t n = 0; n < s.voxels.size(); ++n) kept.emplace(box_index(s.voxels[n].voxel), std::uint32_t(n));
  // The strict ball test of kept voxel c at an offset, and the half-extent of c's box per axis:
  // cover_missing()'s own, which the fallback below hands it.
  auto inside = [&](const SkeletalVoxel& c, int dx, int dy, int dz) { return squared_distance(f.s2, dx, dy, dz) < c.dt * c.dt; };
  auto ext = [&](const SkeletalVoxel& c) {
    Index3 e;
    for (int a = 0; a < 3; ++a) e[a] = int(std::ceil(c.dt / f.grid.spacing[std::size_t(a)]));
    return e;
  };
  auto covers = [&](const SkeletalVoxel& c, int x, int y, int z) {
    return inside(c, x + f.offset[0] - c.voxel[0], y + f.offset[1] - c.voxel[1], z + f.offset[2] - c.voxel[2]);
  };
  std::vector<std::vector<Index3>> rare(static_cast<std::size_t>(Z));
  tbb::parallel_for(tbb::blocked_range<int>(1, Z - 1), [&](const tbb::blocked_range<int>& r) {
    progress.check();
    for (int z = r.begin(); z < r.end(); ++z)
      for (int y = 1; y < Y - 1; ++y)
        for (int x = 1; x < X - 1; ++x) {
          const std::size_t i = f.index(x, y, z);
          if (f.d2[i] == 0) continue;
          const auto w = kept.find(winner[i]);
          if (w == kept.end() || !covers(s.voxels[w->second], x, y, z)) rare[std::size_t(z)].push_back({x, y, z});
        }
  });
  std::size_t rare_count = 0;
  for (const auto& plane : rare) rare_count += plane.size();
  if (double(rare_count) * double(s.voxels.size()) > 4e8) {  // not rare after all: fill the balls
    cover_missing(
        s, f.dims, f.offset, [&](std::size_t i) { return f.d2[i] != 0; }, inside, ext,
        [&](int x, int y, int z) { return euclidean_centre(f, x, y, z); }, progress);
    return;
  }
  std::vector<SkeletalVoxel> added;
  for (const auto& plane : rare)
    for (const Index3& q : plane) {
      bool covered = false;
      for (const SkeletalVoxel& c : s.voxels) {
        // Within the box cover_missing() fills for c.
        const Index3 e = ext(c);
        bool in_box = true;
        for (int a = 0; a < 3 && in_box; ++a)
          in_box = std::abs(q[std::size_t(a)] + f.offset[std::size_t(a)] - c.voxel[std::size_t(a)]) <= e[std::size_t(a)];
        if (in_box && covers(c, q[0], q[1], q[2])) {
          covered = true;
          break;
        }
      }
      if (!covered) added.push_back(euclidean_centre(f, q[0], q[1], q[2]));
    }
  add_centres(s, std::move(added));
}

}  // namespace

bool is_cmb(const ChamferField& f, int i, int j, int k) {
  const int x = i - f.offset[0], y = j - f.offset[1], z = k - f.offset[2];
  if (x < 1 || y < 1 || z < 1 || x >= f.dims[0] - 1 || y >= f.dims[1] - 1 || z >= f.dims[2] - 1)
    return false;
  if (f.d[f.index(x, y, z)] == 0) return false;
  if (f.weights.is345()) return cmb345_at(f, x, y, z);
  return ChamferCmb(f)(x, y, z);
}

Skeleton extract_skeleton(const ChamferField& f, const SkeletonOptions& opt, Progress& progress) {
  return extract_skeleton(f, opt.resolve(metric_of(f)), progress);
}

Skeleton extract_skeleton(const EuclideanField& f, const SkeletonOptions& opt, Progress& progress) {
  return extract_skeleton(f, opt.resolve(metric_of(f)), progress);
}

Skeleton extract_skeleton(const ChamferField& f, const ResolvedSkeleton& opt, Progress& progress) {
  Skeleton s;
  s.grid = f.grid;
  s.metric = metric_of(f);
  s.thinness = opt.thinness;
  s.lossless = opt.lossless;
  if (f.d.empty()) return s;
  const int X = f.dims[0], Z = f.dims[2];
  const double limit = 26.0 * s.thinness;
  const bool fast = f.weights.is345();
  std::optional<ChamferCmb> generic;
  if (!fast && opt.lossless) generic.emplace(f);
  auto cmb = [&](const std::uint16_t* const*, std::size_t, std::size_t, int x, int y, int z) {
    return fast ? cmb345_at(f, x, y, z) : (*generic)(x, y, z);
  };
  std::vector<SliceResult> per_slice(static_cast<std::size_t>(Z));
  tbb::parallel_for(tbb::blocked_range<int>(1, Z - 1, 2), [&](const tbb::blocked_range<int>& r) {
    progress.check();
    for (int z = r.begin(); z < r.end(); ++z) {
      const std::uint16_t* sl[3] = {&f.d[f.index(0, 0, z - 1)], &f.d[f.index(0, 0, z)], &f.d[f.index(0, 0, z + 1)]};
      scan_slice(sl, f.dims, f.offset, z, limit, opt.lossless, cmb, per_slice[std::size_t(z)]);
    }
    progress.update("skeleton", double(r.end()) / Z);
  });
  s = gather(std::move(s), per_slice);
  if (opt.lossless && !fast) {
    int rmax = 0;
    for (const auto& v : s.voxels) rmax = std::max(rmax, int(v.dt));
    Index3 ext;
    for (int a = 0; a < 3; ++a) ext[a] = std::max(1, (rmax - 1) / f.weights(a == 0, a == 1, a == 2));
    const ChamferDistanceTable table(f.weights, ext);
    const auto& w = f.weights;
    cover_missing(
        s, f.dims, f.offset, [&](std::size_t i) { return f.d[i] != 0; },
        [&](const SkeletalVoxel& c, int dx, int dy, int dz) {
          const Index3& e = table.extent();
          if (std::abs(dx) > e[0] || std::abs(dy) > e[1] || std::abs(dz) > e[2]) return false;
          return table(dx, dy, dz) < int(c.dt);
        },
        [&](const SkeletalVoxel& c) {
          const int r = int(c.dt);
          return Index3{(r - 1) / w(1, 0, 0), (r - 1) / w(0, 1, 0), (r - 1) / w(0, 0, 1)};
        },
        [&](int x, int y, int z) {
          const std::uint16_t* sl[3] = {&f.d[f.index(0, 0, z - 1)], &f.d[f.index(0, 0, z)], &f.d[f.index(0, 0, z + 1)]};
          const std::size_t o = std::size_t(x) + std::size_t(y) * X;
          return SkeletalVoxel{{x + f.offset[0], y + f.offset[1], z + f.offset[2]}, double(sl[1][o]),
                               double(score_at(sl, o, std::size_t(X))), true};
        },
        progress);
  }
  return s;
}

Skeleton extract_skeleton(const EuclideanField& f, const ResolvedSkeleton& opt, Progress& progress) {
  Skeleton s;
  s.grid = f.grid;
  s.metric = metric_of(f);
  s.thinness = opt.thinness;
  s.lossless = opt.lossless;
  if (f.d2.empty()) return s;
  const int X = f.dims[0], Y = f.dims[1], Z = f.dims[2];
  const std::size_t slice = std::size_t(X) * std::size_t(Y);
  const double limit = 26.0 * s.thinness;
  std::vector<std::uint8_t> axis;
  std::vector<std::uint32_t> winner;
  if (opt.lossless) axis = euclidean_medial_axis(f, progress, &winner);
  auto cmb = [&](const double* const*, std::size_t, std::size_t, int x, int y, int z) {
    return axis[f.index(x, y, z)] != 0;
  };
  std::vector<SliceResult> per_slice(static_cast<std::size_t>(Z));
  tbb::parallel_for(tbb::blocked_range<int>(1, Z - 1, 4), [&](const tbb::blocked_range<int>& r) {
    progress.check();
    // EDT (sqrt of the squared field) of three slices, rolled along z.
    std::vector<double> buf(3 * slice);
    auto fill = [&](int z, double* dst) {
      const double* src = &f.d2[f.index(0, 0, z)];
      for (std::size_t i = 0; i < slice; ++i) dst[i] = std::sqrt(src[i]);
    };
    double* sl[3] = {buf.data(), buf.data() + slice, buf.data() + 2 * slice};
    fill(r.begin() - 1, sl[0]);
    fill(r.begin(), sl[1]);
    for (int z = r.begin(); z < r.end(); ++z) {
      fill(z + 1, sl[2]);
      const double* csl[3] = {sl[0], sl[1], sl[2]};
      scan_slice(csl, f.dims, f.offset, z, limit, opt.lossless, cmb, per_slice[std::size_t(z)]);
      std::rotate(sl, sl + 1, sl + 3);
    }
    progress.update("skeleton", double(r.end()) / Z);
  });
  s = gather(std::move(s), per_slice);
  // Radii the ball test can use as they are: r*r never exceeds the exact squared distance.
  for (auto& v : s.voxels) v.dt = euclidean_radius(f.at2(v.voxel[0], v.voxel[1], v.voxel[2]));
  if (opt.lossless) cover_missing_euclidean(s, f, winner, progress);
  return s;
}

namespace {
// The DT of `m` on the resolved metric, into f (the one dispatch over the metrics). The object's
// voxels are not counted: the skeleton counts them in its own scan.
void compute_field(ObjectField& f, const Mask& m, const ResolvedSkeleton& opt, Progress& progress) {
  f.metric = opt.metric;
  if (f.metric.kind == MetricKind::euclidean) f.euclidean = euclidean_field(m, progress);
  else f.chamfer = chamfer_field(m, f.metric.weights, {.method = opt.method}, progress);
}
}  // namespace

ObjectField distance_field(Mask m, const ResolvedSkeleton& opt, Progress& progress) {
  ObjectField f;
  compute_field(f, m, opt, progress);
  f.object_voxels = count_nonzero(m);
  f.mask = std::move(m);
  return f;
}

Skeleton extract_skeleton(const Mask& mask, const SkeletonOptions& opt, Progress& progress) {
  return extract_skeleton(mask, opt.resolve(mask.geometry()), progress);
}

Skeleton extract_skeleton(const Mask& mask, const ResolvedSkeleton& r, Progress& progress) {
  ObjectField f;  // without a copy of the mask
  compute_field(f, mask, r, progress);
  return extract_skeleton(f, r, progress);
}

Skeleton extract_skeleton(const ObjectField& f, const ResolvedSkeleton& opt, Progress& progress) {
  if (!(opt.metric == f.metric))
    throw InvalidArgument("the skeleton options were resolved on " + opt.metric.name() + ", the field is on " + f.metric.name());
  return f.metric.kind == MetricKind::euclidean ? extract_skeleton(f.euclidean, opt, progress)
                                                : extract_skeleton(f.chamfer, opt, progress);
}

Grid<std::int32_t> thinness_score(const ChamferField& f) {
  Grid<std::int32_t> out(f.grid, 0);
  if (f.d.empty()) return out;
  const std::size_t X = std::size_t(f.dims[0]);
  for (int z = 1; z < f.dims[2] - 1; ++z) {
    const std::uint16_t* sl[3] = {&f.d[f.index(0, 0, z - 1)], &f.d[f.index(0, 0, z)], &f.d[f.index(0, 0, z + 1)]};
    for (int y = 1; y < f.dims[1] - 1; ++y)
      for (int x = 1; x < f.dims[0] - 1; ++x) {
        const std::size_t o = std::size_t(x) + std::size_t(y) * X;
        if (sl[1][o] == 0) continue;
        out(x + f.offset[0], y + f.offset[1], z + f.offset[2]) = score_at(sl, o, X);
      }
  }
  return out;
}

}  // namespace voxrig
