// Every label's chamfer DT at once (see label_chamfer.hpp).
#include "voxrig/dt/label_chamfer.hpp"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cstddef>
#include <type_traits>
#include <vector>

#include "voxrig/core/error.hpp"
#include "voxrig/dt/chamfer345.hpp"

namespace voxrig {

namespace {

using u16 = std::uint16_t;

template <class T>
class LabelSweeps {
 public:
  LabelSweeps(const Grid<T>& labels, DistanceField& out, const ChamferWeights& w)
      : lab_(labels.data()), d_(out.data()), X_(labels.nx()), Y_(labels.ny()), Z_(labels.nz()), inf_(chamfer_unknown(w)) {
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) w_[dz + 1][dy + 1][dx + 1] = w(dx, dy, dz);
    m_.resize(std::size_t(X_));
  }

  // The forward sweep (dir +1) or the backward one (dir -1), rows in raster order or its reverse.
  void sweep(int dir, Progress& progress) {
    for (int s = 0; s < Z_; ++s) {
      const int z = dir > 0 ? s : Z_ - 1 - s;
      for (int t = 0; t < Y_; ++t) row(dir > 0 ? t : Y_ - 1 - t, z, dir);
      if ((s & 15) == 0) progress.check();
    }
  }

  // For masks without a proven two-pass result: re-propagates, within each label, from every voxel
  // a neighbour of its own label could still lower, until no value changes.
  void verify(Progress& progress) {
    tbb::enumerable_thread_specific<std::vector<std::size_t>> fronts;
    tbb::parallel_for(tbb::blocked_range<int>(0, Z_), [&](const tbb::blocked_range<int>& r) {
      progress.check();
      auto& mine = fronts.local();
      for (int z = r.begin(); z < r.end(); ++z)
        for (int y = 0; y < Y_; ++y)
          for (int x = 0; x < X_; ++x) {
            const std::size_t p = at(x, y, z);
            if (lab_[p] == 0) continue;
            const int dp = d_[p];
            if (any_neighbour(x, y, z, [&](std::size_t q, int w) { return lab_[q] == lab_[p] && d_[q] > dp + w; }))
              mine.push_back(p);
          }
    });
    std::vector<std::size_t> front, next;
    for (auto& f : fronts) front.insert(front.end(), f.begin(), f.end());
    std::sort(front.begin(), front.end());
    std::vector<std::uint64_t> queued((std::size_t(X_) * Y_ * Z_ + 63) / 64, 0);
    std::size_t rounds = 0;
    while (!front.empty()) {
      next.clear();
      for (const std::size_t p : front) {
        const int x = int(p % std::size_t(X_)), y = int(p / std::size_t(X_) % std::size_t(Y_)), z = int(p / (std::size_t(X_) * Y_));
        const int dp = d_[p];
        any_neighbour(x, y, z, [&](std::size_t q, int w) {
          if (lab_[q] == lab_[p] && d_[q] > dp + w) {
            d_[q] = u16(dp + w);
            if (!(queued[q / 64] >> (q % 64) & 1)) {
              queued[q / 64] |= std::uint64_t(1) << (q % 64);
              next.push_back(q);
            }
          }
          return false;
        });
      }
      for (const std::size_t q : next) queued[q / 64] &= ~(std::uint64_t(1) << (q % 64));
      front.swap(next);
      if ((++rounds & 7) == 0) progress.check();
    }
  }

 private:
  std::size_t at(int x, int y, int z) const { return std::size_t(x) + std::size_t(X_) * (std::size_t(y) + std::size_t(Y_) * std::size_t(z)); }

  // Calls f(neighbour index, step weight) for the 26 neighbours inside the grid until it returns true.
  template <class F>
  bool any_neighbour(int x, int y, int z, F&& f) const {
    const bool inner = x > 0 && y > 0 && z > 0 && x < X_ - 1 && y < Y_ - 1 && z < Z_ - 1;
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          if (!dx && !dy && !dz) continue;
          const int i = x + dx, j = y + dy, k = z + dz;
          if (!inner && (i < 0 || j < 0 || k < 0 || i >= X_ || j >= Y_ || k >= Z_)) continue;
          if (f(at(i, j, k), w_[dz + 1][dy + 1][dx + 1])) return true;
        }
    return false;
  }

  // M[x] = min(M[x], the neighbours x - 1, x, x + 1 of a row that hold L[x]'s label plus their
  // weights), for 0 < x < X - 1: branch-free, and restrict so that it vectorises (an int row could
  // otherwise alias unsigned labels).
  static void bulk(int* __restrict M, const T* __restrict L, const T* __restrict NL, const u16* __restrict ND, int X, int wm,
                   int w0, int wp) {
    for (int x = 1; x < X - 1; ++x) {
      const T v = L[x];
      const int a = int(ND[x - 1]) & -int(NL[x - 1] == v);  // loads and masks: no branch to if-convert
      const int b = int(ND[x]) & -int(NL[x] == v);
      const int c = int(ND[x + 1]) & -int(NL[x + 1] == v);
      M[x] = std::min(std::min(M[x], a + wm), std::min(b + w0, c + wp));
    }
  }

  // One row of a sweep: first the neighbours in rows already swept (y - dir of this slice, and
  // the three rows of slice z - dir), elementwise; then the running minimum along x. A neighbour of
  // another value, or outside the grid, reads 0.
  void row(int y, int z, int dir) {
    const T* L = lab_ + at(0, y, z);
    u16* D = d_ + at(0, y, z);
    const int X = X_;
    int first = 0;
    while (first < X && L[first] == 0) ++first;
    if (first == X) return;  // background: stays 0
    int* M = m_.data();
    for (int x = 0; x < X; ++x) M[x] = L[x] == 0 ? 0 : (dir > 0 ? int(inf_) : int(D[x]));
    auto rows_of = [&](int dy, int dz) {
      const int ny = y + dy, nz = z + dz;
      const int wm = w_[dz + 1][dy + 1][0], w0 = w_[dz + 1][dy + 1][1], wp = w_[dz + 1][dy + 1][2];
      if (ny < 0 || nz < 0 || ny >= Y_ || nz >= Z_) {
        const int least = std::min({wm, w0, wp});
        for (int x = 0; x < X; ++x) M[x] = std::min(M[x], least);
        return;
      }
      const T* NL = lab_ + at(0, ny, nz);
      const u16* ND = d_ + at(0, ny, nz);
      auto one = [&](int x) {
        const T v = L[x];
        const int a = x > 0 && NL[x - 1] == v ? int(ND[x - 1]) : 0;
        const int b = NL[x] == v ? int(ND[x]) : 0;
        const int c = x + 1 < X && NL[x + 1] == v ? int(ND[x + 1]) : 0;
        M[x] = std::min({M[x], a + wm, b + w0, c + wp});
      };
      one(0);
      bulk(M, L, NL, ND, X, wm, w0, wp);
      if (X > 1) one(X - 1);
    };
    rows_of(-dir, 0);
    for (int dy = -1; dy <= 1; ++dy) rows_of(dy, -dir);
    const int wx = w_[1][1][2];
    if (dir > 0) {
      int prev = 0;
      for (int x = 0; x < X; ++x) {
        if (L[x] == 0) {
          prev = 0;
          continue;
        }
        const int carry = x > 0 && L[x - 1] == L[x] ? prev : 0;
        prev = std::min(M[x], carry + wx);
        D[x] = u16(prev);
      }
    } else {
      int prev = 0;
      for (int x = X - 1; x >= 0; --x) {
        if (L[x] == 0) {
          prev = 0;
          continue;
        }
        const int carry = x + 1 < X && L[x + 1] == L[x] ? prev : 0;
        prev = std::min(M[x], carry + wx);
        D[x] = u16(prev);
      }
    }
  }

  const T* lab_;
  u16* d_;
  int X_, Y_, Z_;
  u16 inf_;
  int w_[3][3][3];
  std::vector<int> m_;
};

}  // namespace

DistanceField label_chamfer_field(const AnyGrid& labels, const ChamferWeights& weights, Progress& progress) {
  return std::visit(
      [&](const auto& g) -> DistanceField {
        using T = typename std::decay_t<decltype(g)>::value_type;
        if constexpr (!std::is_integral_v<T>) {
          throw InvalidArgument("a label map holds integers; this one holds " + std::string(std::is_same_v<T, float> ? "float" : "double") +
                                " values");
        } else {
          g.geometry().validate();
          DistanceField out(g.geometry(), 0);
          LabelSweeps<T> s(g, out, weights);
          s.sweep(+1, progress);
          progress.update("distance", 0.45);
          s.sweep(-1, progress);
          if (!weights.is345()) s.verify(progress);
          progress.update("distance", 1.0);
          return out;
        }
      },
      labels);
}

}  // namespace voxrig
