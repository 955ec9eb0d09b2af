// Every label of a label map at once (see labels.hpp).
#include "voxrig/pipeline/labels.hpp"

#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <charconv>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <fstream>
#include <functional>
#include <optional>
#include <tuple>
#include <type_traits>
#include <variant>
#include <limits>
#include <mutex>
#include <unordered_map>

#include <nlohmann/json.hpp>

#include "voxrig/core/atomic_file.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/core/memory.hpp"
#include "voxrig/core/text.hpp"
#include "voxrig/dt/chamfer345.hpp"
#include "voxrig/dt/label_chamfer.hpp"
#include "voxrig/filter/filter.hpp"
#include "voxrig/path/centerline_formats.hpp"
#include "voxrig/path/centerline_tree.hpp"
#include "voxrig/pipeline/skeletonize.hpp"
#include "voxrig/tree/tree_io.hpp"

namespace voxrig {

namespace {

std::int64_t parse_label(std::string_view part, std::string_view whole) {
  std::int64_t v = 0;
  const char* b = part.data();
  const char* e = part.data() + part.size();
  const auto [p, ec] = std::from_chars(b, e, v);
  if (part.empty() || ec != std::errc() || p != e)
    throw InvalidArgument("'" + std::string(whole) + "' is not a list of labels and ranges (as 3,7-12)");
  return v;
}

// One x-run of a label: row (y + ny * z) and [x0, x0 + len).
struct Run {
  std::uint32_t row;
  std::int32_t x0, len;
};

struct LabelRuns {
  LabelEntry entry;
  std::vector<Run> runs;
};

void grow(Box3& b, int x0, int x1, int y, int z, bool first) {
  if (first) {
    b.lo = {x0, y, z};
    b.hi = {x1, y, z};
    return;
  }
  b.lo[0] = std::min(b.lo[0], x0), b.hi[0] = std::max(b.hi[0], x1);
  b.lo[1] = std::min(b.lo[1], y), b.hi[1] = std::max(b.hi[1], y);
  b.lo[2] = std::min(b.lo[2], z), b.hi[2] = std::max(b.hi[2], z);
}

std::string type_refusal(const AnyGrid& volume) {
  return "a label map holds integer labels; this volume holds " + std::string(to_string(type_of(volume))) +
         " values (pick one object with --threshold instead)";
}

// f(grid) for the map's integer grid; a float map is refused.
template <class F>
decltype(auto) with_labels(const AnyGrid& volume, F&& f) {
  return std::visit(
      [&](const auto& g) -> decltype(f(std::declval<const Grid<std::uint8_t>&>())) {
        using T = typename std::decay_t<decltype(g)>::value_type;
        if constexpr (std::is_floating_point_v<T>) throw InvalidArgument(type_refusal(volume));
        else return f(g);
      },
      volume);
}

std::string too_many(std::size_t max_labels) {
  return "the volume holds more than " + std::to_string(max_labels) +
         " labels: raise --max-labels (max_labels= in Python) if it is a label map";
}

// The one pass: runs of equal non-zero value, filed by label. `keep_runs` false counts only.
std::vector<LabelRuns> collect(const AnyGrid& volume, std::size_t max_labels, bool keep_runs) {
  return with_labels(volume, [&](const auto& g) -> std::vector<LabelRuns> {
    using T = typename std::decay_t<decltype(g)>::value_type;
    const int nx = g.nx(), ny = g.ny(), nz = g.nz();
    if (std::uint64_t(ny) * std::uint64_t(nz) > std::numeric_limits<std::uint32_t>::max())
      throw InvalidArgument("a label map of over 2^32 rows is not supported");
    std::vector<LabelRuns> labels;
    // Label -> slot: a table for 8- and 16-bit voxels, a hash map otherwise; the last
    // label seen is cached (runs of one label follow each other along a row and down).
    constexpr bool small = sizeof(T) <= 2;
    constexpr long lo = long(std::numeric_limits<T>::min());
    std::vector<std::int32_t> table;
    if constexpr (small) table.assign(std::size_t(long(std::numeric_limits<T>::max()) - lo + 1), -1);
    std::unordered_map<T, std::int32_t> slots;
    T last_value = T(0);
    std::int32_t last_slot = -1;
    auto slot_of = [&](T v) -> std::int32_t {
      if (v == last_value && last_slot >= 0) return last_slot;
      std::int32_t* s;
      if constexpr (small) {
        s = &table[std::size_t(long(v) - lo)];
      } else {
        s = &slots.try_emplace(v, -1).first->second;
      }
      if (*s < 0) {
        if (labels.size() >= max_labels) throw InvalidArgument(too_many(max_labels));
        *s = std::int32_t(labels.size());
        labels.push_back({{std::int64_t(v), 0, {}}, {}});
      }
      last_value = v, last_slot = *s;
      return *s;
    };
    const T* d = g.data();
    for (int z = 0; z < nz; ++z) {
      for (int y = 0; y < ny; ++y) {
        const T* row = d + g.index(0, y, z);
        const std::uint32_t r = std::uint32_t(y) + std::uint32_t(ny) * std::uint32_t(z);
        for (int x = 0; x < nx;) {
          const T v = row[x];
          int e = x + 1;
          while (e < nx && row[e] == v) ++e;
          if (v != T(0)) {
            LabelRuns& L = labels[std::size_t(slot_of(v))];
            grow(L.entry.box, x, e - 1, y, z, L.entry.voxels == 0);
            L.entry.voxels += std::uint64_t(e - x);
            if (keep_runs) L.runs.push_back({r, x, e - x});
          }
          x = e;
        }
      }
    }
    std::sort(labels.begin(), labels.end(),
              [](const LabelRuns& a, const LabelRuns& b) { return a.entry.label < b.entry.label; });
    return labels;
});
}

// The label's voxels as a mask over its box; the geometry's origin is the box corner's.
Mask box_mask(const LabelRuns& L, const Geometry& grid) {
  const Box3& b = L.entry.box;
  Geometry g = grid;
  g.dims = {b.hi[0] - b.lo[0] + 1, b.hi[1] - b.lo[1] + 1, b.hi[2] - b.lo[2] + 1};
  const Vec3 o = grid.index_to_world(Vec3(b.lo[0], b.lo[1], b.lo[2]));
  g.origin = {o.x(), o.y(), o.z()};
  Mask m(g);
  const std::uint32_t ny = std::uint32_t(grid.dims[1]);
  for (const Run& r : L.runs) {
    const int y = int(r.row % ny) - b.lo[1], z = int(r.row / ny) - b.lo[2];
    std::fill_n(m.data() + m.index(r.x0 - b.lo[0], y, z), r.len, std::uint8_t(1));
  }
  return m;
}

// 26-connected pieces of a label from its runs (raster order), by union-find: each run joins
// the runs of the four rows before it ((y-1, z), and y-1, y, y+1 of z-1) that overlap it or touch
// it diagonally. O(runs). With `ids`, each run's piece, numbered 0.. in order of first run.
std::size_t pieces_of(const LabelRuns& L, int ny, std::vector<std::uint32_t>* ids = nullptr) {
  const std::vector<Run>& runs = L.runs;
  const Box3& b = L.entry.box;
  const int by = b.hi[1] - b.lo[1] + 1, bz = b.hi[2] - b.lo[2] + 1;
  // First run of each row of the box (rows in box raster order), runs.size() past the end.
  std::vector<std::uint32_t> first(std::size_t(by) * std::size_t(bz) + 1, std::uint32_t(runs.size()));
  auto row_of = [&](const Run& r) {
    const int y = int(r.row % std::uint32_t(ny)) - b.lo[1], z = int(r.row / std::uint32_t(ny)) - b.lo[2];
    return std::size_t(y) + std::size_t(by) * std::size_t(z);
  };
  for (std::size_t i = runs.size(); i-- > 0;) first[row_of(runs[i])] = std::uint32_t(i);
  for (std::size_t r = first.size() - 1; r-- > 0;) first[r] = std::min(first[r], first[r + 1]);
  std::vector<std::uint32_t> up(runs.size());
  for (std::size_t i = 0; i < up.size(); ++i) up[i] = std::uint32_t(i);
  auto find = [&](std::uint32_t x) {
    while (up[x] != x) x = up[x] = up[up[x]];
    return x;
  };
  std::size_t pieces = runs.size();
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const std::size_t row = row_of(runs[i]);
    const int y = int(row % std::size_t(by)), z = int(row / std::size_t(by));
    const int a0 = runs[i].x0 - 1, a1 = runs[i].x0 + runs[i].len;  // touching: [x0 - 1, x0 + len]
    const std::array<std::array<int, 2>, 4> near = {{{y - 1, z}, {y - 1, z - 1}, {y, z - 1}, {y + 1, z - 1}}};
    for (const auto& [yy, zz] : near) {
      if (yy < 0 || zz < 0 || yy >= by) continue;
      const std::size_t nr = std::size_t(yy) + std::size_t(by) * std::size_t(zz);
      for (std::uint32_t k = first[nr]; k < first[nr + 1]; ++k) {
        const Run& o = runs[k];
        if (o.x0 > a1) break;
        if (o.x0 + o.len - 1 < a0) continue;
        const std::uint32_t p = find(std::uint32_t(i)), q = find(k);
        if (p != q) up[p] = q, --pieces;
      }
    }
  }
  if (ids) {
    ids->assign(runs.size(), 0);
    std::vector<std::uint32_t> number(runs.size(), std::numeric_limits<std::uint32_t>::max());
    std::uint32_t next = 0;
    for (std::size_t i = 0; i < runs.size(); ++i) {
      std::uint32_t& k = number[find(std::uint32_t(i))];
      if (k == std::numeric_limits<std::uint32_t>::max()) k = next++;
      (*ids)[i] = k;
    }
  }
  return pieces;
}

// A skeleton's voxels moved by `delta`, onto `grid`.
Skeleton shifted(Skeleton s, const Index3& delta, const Geometry& grid) {
  s.grid = grid;
  for (SkeletalVoxel& v : s.voxels)
    for (int a = 0; a < 3; ++a) v.voxel[std::size_t(a)] += delta[std::size_t(a)];
  return s;
}

std::int64_t key(std::int64_t v) { return v; }
std::int64_t key(const LabelRuns& L) { return L.entry.label; }

// The first run of each box row (y + by z), runs.size() past the end; rows without runs point at
// the next row's first.
std::vector<std::uint32_t> row_starts(const LabelRuns& L, int ny) {
  const Box3& b = L.entry.box;
  const int by = b.hi[1] - b.lo[1] + 1, bz = b.hi[2] - b.lo[2] + 1;
  std::vector<std::uint32_t> first(std::size_t(by) * std::size_t(bz) + 1, std::uint32_t(L.runs.size()));
  for (std::size_t i = L.runs.size(); i-- > 0;) {
    const Run& r = L.runs[i];
    const int y = int(r.row % std::uint32_t(ny)) - b.lo[1], z = int(r.row / std::uint32_t(ny)) - b.lo[2];
    first[std::size_t(y) + std::size_t(by) * std::size_t(z)] = std::uint32_t(i);
  }
  for (std::size_t r = first.size() - 1; r-- > 0;) first[r] = std::min(first[r], first[r + 1]);
  return first;
}


// A label's piece bookkeeping, with a centreline or a dust threshold: each run's piece, each
// piece's voxels, and the first run of each box row (row_starts), so that finding the run of a
// voxel scans one row's runs.
struct Pieces {
  std::vector<std::uint32_t> of_run;
  std::vector<std::uint64_t> voxels;
  std::vector<std::uint32_t> rows;
  // The run holding full-grid voxel v, or -1.
  long run(const LabelRuns& L, const Index3& v) const {
    const Box3& b = L.entry.box;
    for (int a = 0; a < 3; ++a)
      if (v[std::size_t(a)] < b.lo[std::size_t(a)] || v[std::size_t(a)] > b.hi[std::size_t(a)]) return -1;
    const std::size_t row = std::size_t(v[1] - b.lo[1]) + std::size_t(b.hi[1] - b.lo[1] + 1) * std::size_t(v[2] - b.lo[2]);
    for (std::uint32_t k = rows[row]; k < rows[row + 1]; ++k) {
      const Run& r = L.runs[k];
      if (v[0] < r.x0) return -1;
      if (v[0] < r.x0 + r.len) return long(k);
    }
    return -1;
  }
  long of(const LabelRuns& L, const Index3& full, int) const {
    const long r = run(L, full);
    return r < 0 ? -1 : long(of_run[std::size_t(r)]);
  }
};

std::string dust_reason(std::uint64_t voxels, std::uint64_t dust) {
  return "dust: " + counted(voxels, "voxel") + ", under --dust " + std::to_string(dust);
}

Index3 box_extent(const Box3& b) { return {b.hi[0] - b.lo[0] + 1, b.hi[1] - b.lo[1] + 1, b.hi[2] - b.lo[2] + 1}; }

// Keeps the skeletal voxels (box indexes) of pieces at or above the dust threshold; has[p]: piece
// p kept one.
void drop_dust(Skeleton& s, const LabelRuns& L, const Pieces& P, std::uint64_t dust, int ny, std::vector<char>& has) {
  const Index3 lo = L.entry.box.lo;
  has.assign(P.voxels.size(), 0);
  std::size_t kept = 0;
  for (const SkeletalVoxel& v : s.voxels) {
    const long p = P.of(L, {v.voxel[0] + lo[0], v.voxel[1] + lo[1], v.voxel[2] + lo[2]}, ny);
    if (p < 0 || P.voxels[std::size_t(p)] < dust) continue;
    has[std::size_t(p)] = 1;
    s.voxels[kept++] = v;
  }
  s.voxels.resize(kept);
}

// The deepest voxel (box indexes) of every piece, by the DT `dt` (box indexes) over its runs in
// the rows [z0, z1] (box), x in [x0, x1]: called once on the whole box, or once per tile core.
template <class Dt>
void deepest_of_pieces(const LabelRuns& L, const Pieces& P, int ny, const Box3& core, const Dt& dt,
                       std::vector<SkeletalVoxel>& deepest) {
  const Index3 lo = L.entry.box.lo;
  if (deepest.size() != P.voxels.size()) deepest.assign(P.voxels.size(), SkeletalVoxel{{0, 0, 0}, -1.0, 0.0, false});
  for (std::size_t i = 0; i < L.runs.size(); ++i) {
    const Run& r = L.runs[i];
    const int y = int(r.row % std::uint32_t(ny)) - lo[1], z = int(r.row / std::uint32_t(ny)) - lo[2];
    if (y < core.lo[1] || y > core.hi[1] || z < core.lo[2] || z > core.hi[2]) continue;
    SkeletalVoxel& best = deepest[P.of_run[i]];
    const int x0 = std::max(r.x0 - lo[0], core.lo[0]), x1 = std::min(r.x0 - lo[0] + r.len - 1, core.hi[0]);
    for (int x = x0; x <= x1; ++x) {
      const double d = dt(x, y, z);
      if (d > best.dt) best = SkeletalVoxel{{x, y, z}, d, 0.0, false};
    }
  }
}

// A piece none of whose voxels is skeletal gets its deepest voxel, so that it has a root.
void add_deepest(Skeleton& s, const Pieces& P, std::uint64_t dust, const std::vector<char>& has,
                 const std::vector<SkeletalVoxel>& deepest) {
  for (std::size_t p = 0; p < deepest.size(); ++p)
    if (!has[p] && P.voxels[p] >= dust && deepest[p].dt > 0) s.voxels.push_back(deepest[p]);
}

// Every voxel's thinness test over the whole map, one bit a voxel (each slice's bits start on a
// word of their own, so slices run in parallel). Streams the map once instead of reading nine
// scattered rows for every run of every label.
class ThinBits {
  // sum[x] += the DTs of nl[x - 1 .. x + 1] that hold L[x]'s label, for 0 < x < X - 1 (branch-free;
  // the restrict qualifiers let it vectorise, as an int sum could alias unsigned labels).
  template <class T>
  static void add_row(int* __restrict sum, const T* __restrict L, const T* __restrict nl, const std::uint16_t* __restrict nd, int X) {
    for (int x = 1; x + 1 < X; ++x) {
      const T v = L[x];
      sum[x] += (int(nd[x - 1]) & -int(nl[x - 1] == v)) + (int(nd[x]) & -int(nl[x] == v)) + (int(nd[x + 1]) & -int(nl[x + 1] == v));
    }
  }

 public:
  template <class T>
  ThinBits(const Grid<T>& lab, const DistanceField& dt, double limit, Progress& progress)
      : X_(lab.nx()), Y_(lab.ny()), words_((std::size_t(X_) * std::size_t(Y_) + 63) / 64) {
    const int Z = lab.nz();
    bits_.assign(words_ * std::size_t(Z), 0);
    tbb::parallel_for(tbb::blocked_range<int>(0, Z), [&](const tbb::blocked_range<int>& r) {
      progress.check();
      std::vector<int> sum(static_cast<std::size_t>(X_));
      for (int z = r.begin(); z < r.end(); ++z)
        for (int y = 0; y < Y_; ++y) {
          const T* L = &lab(0, y, z);
          const std::uint16_t* D = &dt(0, y, z);
          if (std::all_of(L, L + X_, [](T v) { return v == 0; })) continue;  // background row
          std::fill(sum.begin(), sum.end(), 0);
          for (int dz = -1; dz <= 1; ++dz)
            for (int dy = -1; dy <= 1; ++dy) {
              if (y + dy < 0 || z + dz < 0 || y + dy >= Y_ || z + dz >= Z) continue;
              const T* nl = &lab(0, y + dy, z + dz);
              const std::uint16_t* nd = &dt(0, y + dy, z + dz);
              add_row(sum.data(), L, nl, nd, X_);
              auto end = [&](int x) {  // the row's two ends, with their bounds
                for (int dx = -1; dx <= 1; ++dx)
                  if (x + dx >= 0 && x + dx < X_ && nl[x + dx] == L[x]) sum[std::size_t(x)] += nd[x + dx];
              };
              end(0);
              if (X_ > 1) end(X_ - 1);
            }
          std::uint64_t* w = bits_.data() + words_ * std::size_t(z);
          const std::size_t o = std::size_t(y) * std::size_t(X_);
          for (int x = 0; x < X_; ++x)
            if (L[x] != 0 && double(27 * int(D[x]) - sum[std::size_t(x)]) > limit) w[(o + std::size_t(x)) / 64] |= std::uint64_t(1) << ((o + std::size_t(x)) % 64);
        }
    });
  }
  bool operator()(int x, int y, int z) const {
    const std::size_t o = std::size_t(y) * std::size_t(X_) + std::size_t(x);
    return bits_[words_ * std::size_t(z) + o / 64] >> (o % 64) & 1;
  }

 private:
  int X_, Y_;
  std::size_t words_;
  std::vector<std::uint64_t> bits_;
};

// ---- One field for every label ------------------------------------------------------------
// With a chamfer metric (not lossless), every label's DT comes from one field over the whole map
// (label_chamfer.hpp, voxel for voxel each label's own), and a label's skeletal voxels are found
// along its runs: each voxel's thinness score, 27 DT(p) minus the 27 DTs around it (a voxel of
// another label, or outside the map, reads 0), against extract_skeleton()'s limit. The same
// voxels, scores and raster order as the label's own box gives, and no box is made: on a dense
// cutout of long cells the boxes summed to 200 times the grid.
struct SharedField {
  const DistanceField* dt = nullptr;  // over the map (a crop: in its own indexes)
  const ThinBits* thin = nullptr;  // the thinness test of every voxel of the map
  const AnyGrid* labels = nullptr;
  Index3 offset{0, 0, 0};             // full-grid index of the map's voxel (0, 0, 0)
  // DT at a full-grid voxel (0 outside the map).
  double at(const Index3& v) const {
    const int x = v[0] - offset[0], y = v[1] - offset[1], z = v[2] - offset[2];
    return dt->contains(x, y, z) ? double((*dt)(x, y, z)) : 0.0;
  }
};

bool shares_field(const ResolvedSkeleton& r, const LabelMapOptions& opt, const AnyGrid& volume) {
  return opt.shared_field && !opt.rig && !r.lossless && r.metric.kind == MetricKind::chamfer && !std::holds_alternative<Grid<float>>(volume) &&
         !std::holds_alternative<Grid<double>>(volume);
}

// The label's skeleton (box indexes) from the shared field: the voxels of its runs whose bit is
// set, with the score extract_skeleton() gives them.
template <class T>
Skeleton skeleton_by_runs(const LabelRuns& L, const Grid<T>& lab, const SharedField& F, const Geometry& grid,
                          const ResolvedSkeleton& r) {
  check_chamfer_fits(r.metric.weights, L.entry.box);  // as the label's own field would
  Skeleton s;
  s.grid = grid;
  s.metric.kind = MetricKind::chamfer;
  s.metric.weights = r.metric.weights;
  s.thinness = r.thinness;
  s.object_voxels = L.entry.voxels;
  const int ny = grid.dims[1];
  const T v = T(L.entry.label);
  const DistanceField& dt = *F.dt;
  const Index3& lo = L.entry.box.lo;
  for (const Run& run : L.runs) {
    const int y = int(run.row % std::uint32_t(ny)) - F.offset[1], z = int(run.row / std::uint32_t(ny)) - F.offset[2];
    const int x0 = run.x0 - F.offset[0];
    for (int x = x0; x < x0 + run.len; ++x) {
      if (!(*F.thin)(x, y, z)) continue;
      int sum = 0;
      for (int dz = -1; dz <= 1; ++dz)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx)
            if (lab.contains(x + dx, y + dy, z + dz) && lab(x + dx, y + dy, z + dz) == v) sum += dt(x + dx, y + dy, z + dz);
      const int c = dt(x, y, z);
      s.voxels.push_back({{x + F.offset[0] - lo[0], y + F.offset[1] - lo[1], z + F.offset[2] - lo[2]}, double(c), double(27 * c - sum), false});
    }
  }
  s.thinness_voxels = s.voxels.size();
  return s;
}

// Bridges a centreline's gaps. Where a label is thinner than the thinness resolves, its skeleton
// is sparse and an edge of its tree can span voxels that no node's ball comes near. Such an edge
// (its balls more than 2 voxels apart) is replaced by the shortest 26-connected path through the
// label between its two nodes (breadth first, in their box grown by 4 voxels), with a node every
// 3 voxels along it taking the smaller radius of the two. Nodes stay on voxels of the label.
template <class Inside>
SkeletonTree bridge_gaps(const SkeletonTree& t, const Inside& inside) {
  const double mm = t.metric.unit_mm(t.grid);
  const double voxel = std::max({t.grid.spacing[0], t.grid.spacing[1], t.grid.spacing[2]});
  std::vector<std::vector<TreeNode>> inserted(t.nodes.size());  // between node i and its parent, parent first
  bool any = false;
  std::vector<Index3> path;
  for (std::size_t i = 0; i < t.nodes.size(); ++i) {
    const TreeNode& a = t.nodes[i];
    if (a.parent < 0) continue;
    const TreeNode& b = t.nodes[std::size_t(a.parent)];
    const Vec3 wa = t.grid.index_to_world(a.position), wb = t.grid.index_to_world(b.position);
    if ((wa - wb).norm() <= (a.dt + b.dt) * mm + 2 * voxel) continue;
    // Breadth first from b to a through the label, in their box grown by 4 voxels, then by 16.
    bool found = false;
    Index3 lo, ext;
    std::vector<std::int32_t> from;
    std::vector<Index3> queue;
    auto id = [&](const Index3& v) {
      return std::size_t(v[0] - lo[0]) + std::size_t(ext[0]) * (std::size_t(v[1] - lo[1]) + std::size_t(ext[1]) * std::size_t(v[2] - lo[2]));
    };
    for (const int margin : {4, 16}) {
      Index3 hi;
      for (int k = 0; k < 3; ++k)
        lo[std::size_t(k)] = std::max(0, std::min(a.voxel[std::size_t(k)], b.voxel[std::size_t(k)]) - margin),
        hi[std::size_t(k)] = std::min(t.grid.dims[std::size_t(k)] - 1, std::max(a.voxel[std::size_t(k)], b.voxel[std::size_t(k)]) + margin);
      ext = {hi[0] - lo[0] + 1, hi[1] - lo[1] + 1, hi[2] - lo[2] + 1};
      const std::size_t n = std::size_t(ext[0]) * std::size_t(ext[1]) * std::size_t(ext[2]);
      if (n > (std::size_t(1) << 22)) break;  // a long jump: left as it is
      from.assign(n, -2);  // -2 unseen, -3 not the label's, -1 the start
      queue.assign(1, b.voxel);
      from[id(b.voxel)] = -1;
      const std::size_t sy = std::size_t(ext[0]), sz = sy * std::size_t(ext[1]);
      for (std::size_t q = 0; q < queue.size() && !found; ++q) {
        const Index3 u = queue[q];
        const std::size_t ku = id(u);
        // The 26 neighbours in raster order, those outside the box left out per axis.
        const int z0 = u[2] > lo[2] ? -1 : 0, z1 = u[2] < hi[2] ? 1 : 0;
        const int y0 = u[1] > lo[1] ? -1 : 0, y1 = u[1] < hi[1] ? 1 : 0;
        const int x0 = u[0] > lo[0] ? -1 : 0, x1 = u[0] < hi[0] ? 1 : 0;
        for (int dz = z0; dz <= z1 && !found; ++dz)
          for (int dy = y0; dy <= y1 && !found; ++dy) {
            const std::size_t row = ku + std::size_t(std::ptrdiff_t(dz) * std::ptrdiff_t(sz) + std::ptrdiff_t(dy) * std::ptrdiff_t(sy));
            for (int dx = x0; dx <= x1; ++dx) {
              const std::size_t k = row + std::size_t(std::ptrdiff_t(dx));
              if (from[k] != -2) continue;
              const Index3 v{u[0] + dx, u[1] + dy, u[2] + dz};
              if (!inside(v)) {
                from[k] = -3;  // not the label's: never asked again
                continue;
              }
              from[k] = std::int32_t(q);
              queue.push_back(v);
              if (v == a.voxel) {
                found = true;
                break;
              }
            }
          }
      }
      if (found) break;
    }
    if (!found) continue;
    path.clear();
    for (std::int32_t q = from[id(a.voxel)]; q >= 0; q = from[id(queue[std::size_t(q)])]) path.push_back(queue[std::size_t(q)]);
    // path: from a's neighbour back to b; nodes every 3 voxels of arc, b's side first.
    std::reverse(path.begin(), path.end());
    double arc = 0;
    Vec3 last(b.voxel[0], b.voxel[1], b.voxel[2]);
    for (std::size_t k = 1; k + 1 < path.size(); ++k) {
      const Vec3 p(path[k][0], path[k][1], path[k][2]);
      arc += (t.grid.index_to_world(p) - t.grid.index_to_world(last)).norm();
      last = p;
      if (arc < 3 * voxel) continue;
      if ((t.grid.index_to_world(Vec3(a.voxel[0], a.voxel[1], a.voxel[2])) - t.grid.index_to_world(p)).norm() < 2 * voxel) break;
      TreeNode nd = a;
      nd.voxel = path[k];
      nd.position = p;
      nd.dt = std::min(a.dt, b.dt);
      nd.cmb = false;
      inserted[i].push_back(nd);
      arc = 0;
    }
    any |= !inserted[i].empty();
  }
  if (!any) return t;
  SkeletonTree out;
  static_cast<Provenance&>(out) = static_cast<const Provenance&>(t);
  const std::vector<std::vector<int>> kids = t.children();
  std::vector<std::pair<int, int>> todo;  // old node, new parent
  for (const int r : t.roots) {
    todo.assign(1, {r, -1});
    while (!todo.empty()) {
      const auto [u, par] = todo.back();
      todo.pop_back();
      int p = par;
      for (TreeNode nd : inserted[std::size_t(u)]) {
        nd.parent = p;
        p = int(out.nodes.size());
        out.nodes.push_back(nd);
      }
      TreeNode nd = t.nodes[std::size_t(u)];
      nd.parent = p;
      const int me = int(out.nodes.size());
      if (p < 0) out.roots.push_back(me);
      out.nodes.push_back(nd);
      for (auto it = kids[std::size_t(u)].rbegin(); it != kids[std::size_t(u)].rend(); ++it) todo.push_back({*it, me});
    }
  }
  out.root = out.roots.empty() ? 0 : out.roots[0];
  out.total_weight = 0;
  for (const TreeNode& nd : out.nodes)
    if (nd.parent >= 0)
      out.total_weight += (out.grid.index_to_world(nd.position) - out.grid.index_to_world(out.nodes[std::size_t(nd.parent)].position)).norm();
  return out;
}

LabelTree one_label(const LabelRuns& L, const Geometry& grid, const LabelMapOptions& opt, const ResolvedSkeleton& r,
                    const SharedField* shared, Progress& progress) {
  LabelTree out;
  out.entry = L.entry;
  const int ny = grid.dims[1];
  const bool pieces = opt.centerline || opt.dust > 0;
  Pieces P;
  out.pieces = pieces_of(L, ny, pieces ? &P.of_run : nullptr);
  if (L.entry.voxels < opt.dust) {
    out.skipped = dust_reason(L.entry.voxels, opt.dust);
    return out;
  }
  if (pieces) {
    P.rows = row_starts(L, ny);
    P.voxels.assign(out.pieces, 0);
    for (std::size_t i = 0; i < L.runs.size(); ++i) P.voxels[P.of_run[i]] += std::uint64_t(L.runs[i].len);
    for (const std::uint64_t v : P.voxels) out.dust_pieces += v < opt.dust;
  }
  const Index3 lo = L.entry.box.lo;
  const std::string name = "label " + std::to_string(L.entry.label);
  try {
    if (opt.rig) {
      // rig_field() on the label's box, as `rig --label L` on the whole grid: the cavities filled,
      // a noisy surface's votes, the better rig. The tree is built on full-grid indexes, and the
      // rig bridges through the object on the whole grid (its paths and pieces, in full-grid
      // indexes, so that its arithmetic is the whole-grid rig's to the last bit). The mask is
      // zero pages but for the label's box (calloc maps them lazily), and the radii are the box
      // field's.
      const RigMaker make = [&](const ObjectField& f, Skeleton s, RigStats* st) {
        if (pieces) {
          std::vector<char> has;
          drop_dust(s, L, P, opt.dust, ny, has);
        }
        if (s.voxels.empty())
          throw InvalidData("no voxel of a piece over --dust " + std::to_string(opt.dust) + " passes thinness " +
                            std::to_string(s.thinness) + ": lower the thinness");
        const std::size_t skeletal = s.voxels.size();
        const SkeletonTree tree = build_skeleton_tree(shifted(std::move(s), lo, grid), opt.tree, progress);
        const std::size_t n = grid.voxel_count();
        std::shared_ptr<std::uint8_t> zeros(static_cast<std::uint8_t*>(std::calloc(n, 1)), std::free);
        if (!zeros) throw OverBudget("cannot map a " + format_bytes(n) + " mask for label " + std::to_string(L.entry.label));
        Mask full = Mask::borrow(grid, zeros.get(), zeros);
        const Index3 e = f.mask.dims();
        for (int z = 0; z < e[2]; ++z)
          for (int y = 0; y < e[1]; ++y)
            std::copy_n(f.mask.data() + f.mask.index(0, y, z), e[0], full.data() + full.index(lo[0], y + lo[1], z + lo[2]));
        RestObject obj;
        obj.mask = &full;
        obj.radius = [box = rest_object(f).radius, lo](const Index3& v) {
          return box({v[0] - lo[0], v[1] - lo[1], v[2] - lo[2]});
        };
        SkeletonTree rigged = build_rig(tree, *opt.rig, &obj, progress, st);
        st->skeletal_voxels = skeletal;  // build_rig() sets the rest of the stats
        return rigged;
      };
      RigStats st;  // of the rig kept: the object's own, or its vote's
      RigField rf = rig_field(box_mask(L, grid), r, opt.tree, *opt.rig, progress, nullptr, &st, name, make);
      out.skeletal_voxels = st.skeletal_voxels;
      out.nodes = rf.rig.nodes.size();
      out.joints = rf.rig.rig ? rf.rig.rig->joints.size() : 0;
      out.tree = std::move(rf.rig);
      return out;
    }
    std::optional<ObjectField> f;  // the box's field (not when tiled)
    std::function<double(int, int, int)> box_dt;
    std::vector<SkeletalVoxel> deepest;
    Skeleton s;
    if (shared) {
      s = with_labels(*shared->labels, [&](const auto& g) { return skeleton_by_runs(L, g, *shared, grid, r); });
      if (opt.centerline)
        deepest_of_pieces(L, P, ny, Box3{{0, 0, 0}, box_extent(L.entry.box)},
                          [&](int x, int y, int z) { return shared->at({x + lo[0], y + lo[1], z + lo[2]}); }, deepest);
    } else {
      Mask box = box_mask(L, grid);
      f.emplace(field_from_mask(std::move(box), r, progress, nullptr, name));
      const bool euclid = f->metric.kind == MetricKind::euclidean;
      box_dt = [&f, euclid](int x, int y, int z) {
        return euclid ? euclidean_radius(f->euclidean.at2(x, y, z)) : double(f->chamfer.at(x, y, z));
      };
      s = extract_skeleton(*f, r, progress);
      if (opt.centerline) deepest_of_pieces(L, P, ny, Box3{{0, 0, 0}, box_extent(L.entry.box)}, box_dt, deepest);
    }
    if (!opt.centerline && s.voxels.empty())
      throw InvalidData("no voxel passes thinness " + std::to_string(s.thinness) + ": lower the thinness");
    if (pieces) {
      std::vector<char> has;
      drop_dust(s, L, P, opt.dust, ny, has);
      if (opt.centerline) add_deepest(s, P, opt.dust, has, deepest);
    }
    if (s.voxels.empty())
      throw InvalidData(opt.centerline ? "every piece is under --dust " + std::to_string(opt.dust)
                                       : "no voxel of a piece over --dust " + std::to_string(opt.dust) +
                                             " passes thinness " + std::to_string(s.thinness) + ": lower the thinness");
    out.skeletal_voxels = s.voxels.size();
    SkeletonTree tree;
    if (opt.centerline) {
      // Each piece's own MST: the pieces are set apart along x by more than any edge within one
      // can weigh, so the spanning tree spans each piece before it joins two (the cut property),
      // and those joins are then cut. A piece's tree never runs through another piece.
      const Index3 e = box_extent(L.entry.box);
      const auto& sp = grid.spacing;
      const int gap = int(std::ceil(4 * (e[0] * sp[0] + e[1] * sp[1] + e[2] * sp[2]) / sp[0])) + 16;
      if (double(gap) * double(P.voxels.size()) > 1e9) throw OverBudget("label " + std::to_string(L.entry.label) + " has too many pieces");
      for (SkeletalVoxel& v : s.voxels)
        v.voxel[0] += gap * int(P.of(L, {v.voxel[0] + lo[0], v.voxel[1] + lo[1], v.voxel[2] + lo[2]}, ny));
      tree = build_skeleton_tree(shifted(std::move(s), lo, grid), opt.tree, progress);
      std::vector<int> piece(tree.nodes.size());
      for (std::size_t i = 0; i < piece.size(); ++i) {
        TreeNode& n = tree.nodes[i];
        piece[i] = (n.voxel[0] - lo[0]) / gap;
        n.voxel[0] -= gap * piece[i];
        n.position.x() -= gap * piece[i];
      }
      tree = centerline_tree(tree, piece, *opt.centerline, nullptr, progress);
      if (shared) {  // whether a voxel is the label's: one look in the map, not a search of its row
        tree = with_labels(*shared->labels, [&](const auto& g) {
          using T = typename std::decay_t<decltype(g)>::value_type;
          const T v = T(L.entry.label);
          const Index3& o = shared->offset;
          return bridge_gaps(tree, [&](const Index3& q) {
            const int x = q[0] - o[0], y = q[1] - o[1], z = q[2] - o[2];
            return g.contains(x, y, z) && g(x, y, z) == v;
          });
        });
      } else {
        tree = bridge_gaps(tree, [&](const Index3& q) { return P.run(L, q) >= 0; });
      }
    } else {
      // The tree is built on full-grid indexes: the very input `--label L` gives the MST.
      tree = build_skeleton_tree(shifted(std::move(s), lo, grid), opt.tree, progress);
    }
    out.nodes = tree.nodes.size();
    out.joints = tree.rig ? tree.rig->joints.size() : 0;
    out.tree = std::move(tree);
  } catch (const OverBudget&) {
    throw;
  } catch (const InvalidData& e) {
    out.skipped = e.what();
  }
  return out;
}

}  // namespace

LabelSet LabelSet::parse(std::string_view text) {
  LabelSet s;
  std::size_t at = 0;
  while (at <= text.size()) {
    const std::size_t comma = std::min(text.find(',', at), text.size());
    std::string_view part = text.substr(at, comma - at);
    while (!part.empty() && part.front() == ' ') part.remove_prefix(1);
    while (!part.empty() && part.back() == ' ') part.remove_suffix(1);
    // A dash after the first character separates a range (a leading one is a minus sign).
    const std::size_t dash = part.size() > 1 ? part.find('-', 1) : std::string_view::npos;
    if (dash == std::string_view::npos) {
      const std::int64_t v = parse_label(part, text);
      s.ranges_.push_back({v, v});
    } else {
      const std::int64_t a = parse_label(part.substr(0, dash), text), b = parse_label(part.substr(dash + 1), text);
      if (b < a) throw InvalidArgument("'" + std::string(part) + "': a range A-B needs A <= B");
      s.ranges_.push_back({a, b});
    }
    at = comma + 1;
  }
  return s;
}

bool LabelSet::contains(std::int64_t label) const {
  for (const auto& [a, b] : ranges_)
    if (label >= a && label <= b) return true;
  return false;
}

void LabelMapOptions::validate() const {
  skeleton.validate();
  tree.validate();
  if (rig) rig->validate();
  if (max_labels == 0) throw InvalidArgument("max_labels must be at least 1");
  if (centerline) {
    centerline->validate();
    if (skeleton.lossless)
      throw InvalidArgument("--format swc writes centrelines, which leave out the lossless skeleton's balls: drop --lossless");
    if (rig) throw InvalidArgument("--format swc writes skeletons' centrelines, not rigs");
  }
}

std::vector<LabelEntry> label_entries(const AnyGrid& volume, std::size_t max_labels) {
  std::vector<LabelEntry> out;
  for (auto& L : collect(volume, max_labels, false)) out.push_back(L.entry);
  return out;
}

namespace {

// A crop's runs and boxes moved onto the full grid it was cut from (voxel (0,0,0) of the crop is
// `offset`); raster order is kept, as the crop's rows are in the full grid's order.
void place(std::vector<LabelRuns>& all, const Geometry& crop, const Geometry& full, const Index3& offset) {
  for (int a = 0; a < 3; ++a)
    if (offset[std::size_t(a)] < 0 || offset[std::size_t(a)] + crop.dims[std::size_t(a)] > full.dims[std::size_t(a)])
      throw InvalidArgument("the crop does not lie inside the grid it was cut from");
  if (std::uint64_t(full.dims[1]) * std::uint64_t(full.dims[2]) > std::numeric_limits<std::uint32_t>::max())
    throw InvalidArgument("a label map of over 2^32 rows is not supported");
  const std::uint32_t cy = std::uint32_t(crop.dims[1]), ny = std::uint32_t(full.dims[1]);
  for (LabelRuns& L : all) {
    for (int a = 0; a < 3; ++a) L.entry.box.lo[std::size_t(a)] += offset[std::size_t(a)], L.entry.box.hi[std::size_t(a)] += offset[std::size_t(a)];
    for (Run& r : L.runs) {
      const std::uint32_t y = r.row % cy + std::uint32_t(offset[1]), z = r.row / cy + std::uint32_t(offset[2]);
      r.row = y + ny * z;
      r.x0 += offset[0];
    }
  }
}

std::vector<LabelEntry> trees_of(const AnyGrid& volume, const Geometry* full, const Index3& offset, const LabelMapOptions& opt,
                                 const std::function<void(LabelTree&&)>& sink, Progress& progress, Timings* timings) {
  opt.validate();
  const Geometry& grid = full ? *full : geometry_of(volume);
  const ResolvedSkeleton r = opt.skeleton.resolve(grid);  // every label's box has the grid's spacing
  // One DT for every label where the metric allows it (else each label's box gets its own),
  // computed beside the pass that files the runs (each is one thread's sweep over the map).
  std::optional<DistanceField> field;
  std::optional<ThinBits> thin;
  SharedField shared{nullptr, nullptr, &volume, offset};
  bool fits = shares_field(r, opt, volume);
  if (fits) {
    try {
      check_memory(std::uint64_t(geometry_of(volume).voxel_count()) * sizeof(std::uint16_t), "every label's distance field");
    } catch (const OverBudget&) {
      fits = false;  // the labels' own boxes give the same trees in less memory
    }
  }
  std::vector<LabelRuns> all;
  double runs_s = 0, dt_s = 0;
  auto clock = [](double& seconds, auto&& f) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  tbb::parallel_invoke([&] { clock(runs_s, [&] { all = collect(volume, opt.max_labels, true); }); },
                       [&] {
                         if (fits) clock(dt_s, [&] { field.emplace(label_chamfer_field(volume, r.metric.weights, progress)); });
                       });
  if (timings) {
    timings->add("label_runs", runs_s);
    if (fits) timings->add("distance", dt_s);
  }
  if (fits) {
    shared.dt = &*field;
    auto test = [&] { return with_labels(volume, [&](const auto& g) { return ThinBits(g, *field, 26.0 * r.thinness, progress); }); };
    thin.emplace(timings ? timings->time("thinness", test) : test());
    shared.thin = &*thin;
  }
  if (full) place(all, geometry_of(volume), *full, offset);
  std::uint64_t run_bytes = 0, runs = 0;
  for (const auto& L : all) run_bytes += L.runs.capacity() * sizeof(Run), runs += L.runs.size();
  check_memory(run_bytes, "the label map's run list (" + counted(runs, "run") + ")");
  std::vector<LabelRuns> picked;
  if (opt.labels) {
    std::vector<LabelCount> counts;
    for (const auto& L : all) counts.push_back({double(L.entry.label), L.entry.voxels});
    // Every single label named must be present (a range may span absent ones).
    std::vector<std::int64_t> absent;
    for (const auto& [a, b] : opt.labels->ranges())
      if (a == b && !std::binary_search(all.begin(), all.end(), a,
                                        [](const auto& x, const auto& y) { return key(x) < key(y); }))
        absent.push_back(a);
    if (!absent.empty()) {
      std::string names;
      for (std::size_t i = 0; i < absent.size() && i < 8; ++i) names += (i ? ", " : "") + std::to_string(absent[i]);
      if (absent.size() > 8) names += ", ...";
      throw InvalidArgument(counted(std::uint64_t(absent.size()), "label") + " asked for " +
                            (absent.size() == 1 ? "is" : "are") + " not in the volume (" + names + "); it holds " +
                            describe_labels(counts));
    }
    for (auto& L : all)
      if (opt.labels->contains(L.entry.label)) picked.push_back(std::move(L));
    if (picked.empty()) throw InvalidArgument("no label of the volume is in the list; it holds " + describe_labels(counts));
  } else {
    picked = std::move(all);
    if (picked.empty()) throw InvalidData("the volume holds no label but 0 (background)");
  }
  all.clear();

  std::vector<LabelEntry> entries;
  for (const auto& L : picked) entries.push_back(L.entry);
  // Largest box first, so the long ones do not start last.
  std::vector<std::size_t> order(picked.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  auto box_voxels = [&](std::size_t i) {
    const Box3& b = picked[i].entry.box;
    return std::uint64_t(b.hi[0] - b.lo[0] + 1) * std::uint64_t(b.hi[1] - b.lo[1] + 1) * std::uint64_t(b.hi[2] - b.lo[2] + 1);
  };
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return box_voxels(a) > box_voxels(b); });

  std::mutex sink_mu;
  std::atomic<std::size_t> done{0};
  const std::size_t n = order.size();
  auto run = [&] {
    tbb::parallel_for(std::size_t(0), n, [&](std::size_t k) {
      progress.check();
      LabelRuns& L = picked[order[k]];
      LabelTree t = one_label(L, grid, opt, r, shared.dt ? &shared : nullptr, null_progress());
      std::vector<Run>().swap(L.runs);  // its runs are no longer needed
      {
        const std::lock_guard<std::mutex> lock(sink_mu);
        progress.check();
        sink(std::move(t));
      }
      progress.update("labels", double(++done) / double(n));
    });
  };
  if (timings)
    timings->time("skeletons", run);
  else
    run();
  return entries;
}

}  // namespace

std::vector<LabelEntry> label_trees(const AnyGrid& volume, const LabelMapOptions& opt,
                                    const std::function<void(LabelTree&&)>& sink, Progress& progress, Timings* timings) {
  return trees_of(volume, nullptr, {0, 0, 0}, opt, sink, progress, timings);
}

std::map<std::int64_t, LabelTree> label_trees_in(const AnyGrid& crop, const Index3& offset, const Geometry& grid,
                                                  const LabelMapOptions& opt, Progress& progress) {
  grid.validate();
  std::map<std::int64_t, LabelTree> out;
  trees_of(crop, &grid, offset, opt, [&](LabelTree&& t) { out.emplace(t.entry.label, std::move(t)); }, progress, nullptr);
  return out;
}

std::map<std::int64_t, LabelTree> label_trees(const AnyGrid& volume, const LabelMapOptions& opt, Progress& progress,
                                               Timings* timings) {
  std::map<std::int64_t, LabelTree> out;
  label_trees(
      volume, opt, [&](LabelTree&& t) { out.emplace(t.entry.label, std::move(t)); }, progress, timings);
  return out;
}

namespace {

std::string label_file(std::int64_t label, bool swc = false) {
  return "label_" + std::to_string(label) + (swc ? ".swc" : ".json");
}

nlohmann::json box_json(const Box3& b) { return {{"lo", b.lo}, {"hi", b.hi}}; }

}  // namespace

LabelFolder write_label_folder(const std::filesystem::path& dir, const AnyGrid& volume, const LabelMapOptions& opt,
                               Progress& progress, Timings* timings) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec))
    throw InvalidArgument("'" + dir.string() + "' is a file: the labels are written into a folder");
  opt.validate();
  // Checks before the folder is made, so a refused run leaves nothing.
  const Geometry& grid = geometry_of(volume);
  const ResolvedSkeleton r = opt.skeleton.resolve(grid);
  if (std::holds_alternative<Grid<float>>(volume) || std::holds_alternative<Grid<double>>(volume))
    throw InvalidArgument(type_refusal(volume));
  // A folder this call makes is removed again when it fails (a refused label list, Ctrl-C).
  struct MadeFolder {
    fs::path dir;
    bool made = false, keep = false;
    ~MadeFolder() {
      std::error_code e;
      if (made && !keep && fs::is_empty(dir, e)) fs::remove(dir, e);
    }
  } made{dir};
  made.made = fs::create_directories(dir, ec);
  if (ec) throw IoError("cannot create the folder '" + dir.string() + "': " + ec.message());
  AtomicOutput out(dir / "labels.json");
  LabelFolder folder;
  folder.dir = dir;
  folder.rig = opt.rig.has_value();
  folder.swc = opt.centerline.has_value();
  double write_s = 0;
  label_trees(
      volume, opt,
      [&](LabelTree&& t) {
        Timings w;
        if (t.skipped.empty())
          w.time("write", [&] {
            if (folder.swc)
              write_swc_in_place(out.staging() / label_file(t.entry.label, true), t.tree);
            else
              write_tree_in_place(out.staging() / label_file(t.entry.label), t.tree);
          });
        write_s += w.total();
        LabelTree summary = std::move(t);
        summary.tree = SkeletonTree();
        folder.labels.push_back(std::move(summary));
      },
      progress, timings);
  std::sort(folder.labels.begin(), folder.labels.end(),
            [](const LabelTree& a, const LabelTree& b) { return a.entry.label < b.entry.label; });
  Timings w;
  w.time("write", [&] {
    const Metric& m = r.metric;
    nlohmann::json j = {{"format", "voxrig-labels"},
                        {"version", 1},
                        {"grid", {{"dims", grid.dims}, {"spacing", grid.spacing}, {"origin", grid.origin}, {"direction", grid.direction}}},
                        {"metric", m.name()},
                        {"thinness", r.thinness},
                        {"alpha", opt.tree.alpha},
                        {"lossless", opt.skeleton.lossless},
                        {"rig", folder.rig},
                        {"files", folder.swc ? "swc" : "json"},
                        {"dust", opt.dust}};
    if (folder.swc)
      j["centerline"] = {{"significance", opt.centerline->significance}, {"step", opt.centerline->step}};
    nlohmann::json list = nlohmann::json::array();
    for (const LabelTree& t : folder.labels) {
      nlohmann::json e = {{"label", t.entry.label},
                          {"voxels", t.entry.voxels},
                          {"nodes", t.nodes},
                          {"pieces", t.pieces},
                          {"skeletal_voxels", t.skeletal_voxels},
                          {"box", box_json(t.entry.box)}};
      if (folder.rig) e["joints"] = t.joints;
      if (opt.dust > 0) e["dust_pieces"] = t.dust_pieces;
      if (t.skipped.empty())
        e["file"] = label_file(t.entry.label, folder.swc);
      else
        e["skipped"] = t.skipped;
      list.push_back(std::move(e));
    }
    // One label a line: a folder of thousands of labels stays readable.
    j["labels"] = nlohmann::json::array();
    std::string text = j.dump(1);
    const std::string marker = "\"labels\": []";
    const std::size_t at = text.find(marker) + marker.size() - 1;
    std::string lines;
    for (std::size_t i = 0; i < list.size(); ++i) lines += std::string(i ? ",\n  " : "\n  ") + list[i].dump();
    text.insert(at, lines + "\n ");
    text += "\n";
    write_text_in_place(out.path(), text, dir / "labels.json");
    out.commit();
    made.keep = true;
  });
  if (timings) timings->add("write", write_s + w.total());
  return folder;
}

bool is_label_folder(const std::filesystem::path& path) {
  std::error_code ec;
  return std::filesystem::is_directory(path, ec) && std::filesystem::is_regular_file(path / "labels.json", ec);
}

LabelFolder read_label_folder(const std::filesystem::path& dir) {
  const std::filesystem::path index = dir / "labels.json";
  if (!is_label_folder(dir)) throw IoError("'" + dir.string() + "' is not a label folder (no labels.json in it)");
  protect_input(index);
  std::ifstream f(index, std::ios::binary);
  if (!f) throw IoError("cannot read '" + index.string() + "'");
  const std::string where = "'" + index.string() + "'";
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(f);
  } catch (const nlohmann::json::exception& e) {
    throw InvalidData(where + " is not JSON: " + e.what());
  }
  auto bad = [&](const std::string& place) { return InvalidData(where + ": " + place + " is missing or malformed"); };
  if (!j.is_object() || j.value("format", "") != "voxrig-labels") throw InvalidData(where + " is not a voxrig label index");
  if (!j.contains("labels") || !j["labels"].is_array()) throw bad("labels");
  LabelFolder out;
  out.dir = dir;
  out.rig = j.value("rig", false);
  if (const auto files = j.find("files"); files != j.end()) {
    if (!files->is_string() || (*files != "swc" && *files != "json")) throw bad("files");
    out.swc = *files == "swc";
  }
  out.header = provenance_from_json(j, index.string());
  std::size_t i = 0;
  for (const auto& e : j["labels"]) {
    const std::string place = "labels[" + std::to_string(i++) + "]";
    try {
      LabelTree t;
      t.entry.label = e.at("label").get<std::int64_t>();
      t.entry.voxels = e.at("voxels").get<std::uint64_t>();
      t.entry.box.lo = e.at("box").at("lo").get<Index3>();
      t.entry.box.hi = e.at("box").at("hi").get<Index3>();
      t.pieces = e.at("pieces").get<std::size_t>();
      t.skeletal_voxels = e.value("skeletal_voxels", std::size_t(0));
      t.nodes = e.at("nodes").get<std::size_t>();
      t.joints = e.value("joints", std::size_t(0));
      t.dust_pieces = e.value("dust_pieces", std::size_t(0));
      t.skipped = e.value("skipped", std::string());
      if (t.skipped.empty()) {
        const std::string file = e.at("file").get<std::string>();
        if (file != label_file(t.entry.label, out.swc)) throw bad(place + ".file");
      }
      out.labels.push_back(std::move(t));
    } catch (const nlohmann::json::exception&) {
      throw bad(place);
    }
  }
  return out;
}

SkeletonTree read_label_tree(const LabelFolder& folder, const LabelTree& label) {
  if (!label.skipped.empty())
    throw InvalidData("label " + std::to_string(label.entry.label) + " has no tree: " + label.skipped);
  if (folder.swc) return read_swc(folder.dir / label_file(label.entry.label, true), folder.header);
  return read_tree(folder.dir / label_file(label.entry.label));
}

}  // namespace voxrig
