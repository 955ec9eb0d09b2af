#include "voxrig/dt/euclidean.hpp"

#include <tbb/parallel_for.h>

#include <cmath>
#include <algorithm>
#include <cstring>
#include <limits>
#include <utility>
#include <vector>

#include "voxrig/core/error.hpp"
#include "voxrig/core/segment.hpp"

namespace voxrig {

SquaredSpacing squared_spacing(const std::array<double, 3>& s) { return {s[0] * s[0], s[1] * s[1], s[2] * s[2]}; }

double euclidean_radius(double d2) {
  double r = std::sqrt(d2);
  while (r > 0 && r * r > d2) r = std::nextafter(r, 0.0);
  return r;
}

namespace {

// One line of the lower-envelope pass: out[t] = min over q of f[q] + s2 (t - q)^2, for n samples.
// v, z are scratch of n and n + 1 entries. Every f is finite (each line holds background).
// Lower envelope of the parabolas f(q) + s2 (t - q)^2 over the sites q in [0, n) that keep(q)
// accepts: v receives the parabolas, z their boundaries (z[0] = -inf), g scratch; returns the
// index of the last parabola (-1: no site). The abscissas only guide the callers, which confirm
// near boundaries by direct comparison (a reciprocal table `rec` replaces the divisions).
template <class F, class Keep>
int lower_envelope(int n, double s2, const F& f, const Keep& keep, std::vector<int>& v, std::vector<double>& z,
                   std::vector<double>& g, const std::vector<double>& rec) {
  const double inf = std::numeric_limits<double>::infinity();
  const double c = 0.5 / s2;
  int k = -1;
  for (int q = 0; q < n; ++q) {
    if (!keep(q)) continue;
    const double gq = f(q) + s2 * double(long(q) * q);
    g[std::size_t(q)] = gq;
    double s = -inf;
    while (k >= 0) {
      const int p = v[std::size_t(k)];
      s = (gq - g[std::size_t(p)]) * c * rec[std::size_t(q - p)];
      if (s > z[std::size_t(k)]) break;
      --k;
    }
    ++k;
    v[std::size_t(k)] = q;
    z[std::size_t(k)] = k == 0 ? -inf : s;
    z[std::size_t(k) + 1] = inf;
  }
  return k;
}

std::vector<double> reciprocals(int n) {
  std::vector<double> r(std::size_t(n) + 1, 0.0);
  for (int d = 1; d <= n; ++d) r[std::size_t(d)] = 1.0 / d;
  return r;
}

// One row of pass x: out[x] = s2x * (steps to the nearest background voxel)^2 for the n voxels of
// src, the positions -1 and n counted as background (the pad).
// dist[x] = steps along the row to its nearest background voxel (the pad at -1 and n included).
void row_steps(const std::uint8_t* src, int n, int* dist) {
  int last = -1;
  for (int x = 0; x < n; ++x) {
    if (!src[x]) last = x;
    dist[x] = x - last;
  }
  last = n;
  for (int x = n - 1; x >= 0; --x) {
    if (!src[x]) last = x;
    dist[x] = std::min(dist[x], last - x);
  }
}

void edt_row(const std::uint8_t* src, int n, double s2x, int* dist, double* out) {
  row_steps(src, n, dist);
  for (int x = 0; x < n; ++x) out[x] = s2x * double(long(dist[x]) * dist[x]);
}

struct Envelope {
  std::vector<int> v;
  std::vector<double> z, g, rec;
  void resize(int n) {
    v.resize(std::size_t(n));
    z.resize(std::size_t(n) + 1);
    g.resize(std::size_t(n));
    rec = reciprocals(n);
  }
  // Lower envelope of f[0..n); writes the result into `out` with the given stride. The sites are the
  // samples with f > 0 and the two ends of every run of background samples (f == 0): inside a
  // run the result is 0, beyond it only its ends can be nearest. The abscissas z are only a
  // guide (a reciprocal table instead of divisions): each result is confirmed against the
  // neighbouring parabolas by direct comparison wherever a boundary is near.
  void run(int n, double s2, const double* f, double* out, std::ptrdiff_t stride) {
    run_with_site(n, s2, f, [&](int t, double best, int) { out[std::ptrdiff_t(t) * stride] = best; });
  }
  // The same envelope, handing each object sample t its minimum and a site q that attains it to
  // emit(t, value, q); background samples (f == 0) are skipped (their result is 0).
  template <class Emit>
  void run_with_site(int n, double s2, const double* f, const Emit& emit) {
    auto keep = [&](int q) {
      return !(f[std::size_t(q)] == 0 && q > 0 && q < n - 1 && f[std::size_t(q) - 1] == 0 && f[std::size_t(q) + 1] == 0);
    };
    int k = lower_envelope(n, s2, [&](int q) { return f[std::size_t(q)]; }, keep, v, z, g, rec);
    const int last = k;
    auto val = [&](int q, int t) { return f[std::size_t(q)] + s2 * double(long(t - q) * long(t - q)); };
    k = 0;
    for (int t = 0; t < n; ++t) {
      if (f[std::size_t(t)] == 0) {
        emit(t, 0.0, t);
        continue;
      }
      while (k < last && z[std::size_t(k) + 1] < t) ++k;
      int site = v[std::size_t(k)];
      double best = val(site, t);
      const double tol = 1e-6 * (1.0 + std::abs(double(t)));
      auto consider = [&](int q) {
        const double w = val(q, t);
        if (w < best) best = w, site = q;
      };
      if (k > 0 && t - z[std::size_t(k)] < tol) consider(v[std::size_t(k) - 1]);
      if (k < last && z[std::size_t(k) + 1] - t < tol) consider(v[std::size_t(k) + 1]);
      emit(t, best, site);
    }
  }
};

// The upper envelope max over sites q of h[q] - s2 (t - q)^2 along one line, over the sites with
// h > 0 only (a site with no positive power cannot win anywhere later), with the winning site.
struct UpperEnvelope {
  std::vector<int> v;
  std::vector<double> z, h, g, rec;
  void resize(int n) {
    v.resize(std::size_t(n));
    z.resize(std::size_t(n) + 1);
    h.resize(std::size_t(n));
    g.resize(std::size_t(n));
    rec = reciprocals(n);
  }
  // Fills out[t] (power) and win[t] (index into the line) for t = 0..n-1; -inf / -1 where no site.
  void run(int n, double s2, double* out, int* win) {
    const double inf = std::numeric_limits<double>::infinity();
    // The upper envelope of h - s2 (t - q)^2 is the lower envelope of -h + s2 (t - q)^2.
    int k = lower_envelope(n, s2, [&](int q) { return -h[std::size_t(q)]; },
                           [&](int q) { return h[std::size_t(q)] > 0; }, v, z, g, rec);
    if (k < 0) {
      for (int t = 0; t < n; ++t) out[t] = -inf, win[t] = -1;
      return;
    }
    const int last = k;
    k = 0;
    for (int t = 0; t < n; ++t) {
      while (k < last && z[std::size_t(k) + 1] < t) ++k;
      int best = v[std::size_t(k)];
      double val = h[std::size_t(best)] - s2 * double(long(t - best) * long(t - best));
      for (int d : {-1, 1}) {  // confirm against the neighbours in the envelope
        const int kk = k + d;
        if (kk < 0 || kk > last) continue;
        const int c = v[std::size_t(kk)];
        const double w = h[std::size_t(c)] - s2 * double(long(t - c) * long(t - c));
        if (w > val || (w == val && c < best)) val = w, best = c;
      }
      out[t] = val;
      win[t] = best;
    }
  }
};

}  // namespace

std::vector<std::uint8_t> euclidean_medial_axis(const EuclideanField& f, Progress& progress,
                                                std::vector<std::uint32_t>* winners) {
  std::vector<std::uint8_t> keep(f.d2.size(), 0);
  if (f.d2.empty()) return keep;
  const int X = f.dims[0], Y = f.dims[1], Z = f.dims[2];
  const std::size_t N = f.d2.size();
  std::vector<double> g(N);
  std::vector<std::uint32_t> src(N);
  if (N > std::numeric_limits<std::uint32_t>::max()) throw InvalidData("the object's box is too large for the medial axis");
  // Pass x: each site's own power along its row.
  tbb::parallel_for(tbb::blocked_range<int>(0, Z), [&](const tbb::blocked_range<int>& r) {
    progress.check();
    UpperEnvelope env;
    env.resize(X);
    std::vector<int> win(static_cast<std::size_t>(X));
    for (int z = r.begin(); z < r.end(); ++z)
      for (int y = 0; y < Y; ++y) {
        const std::size_t row = f.index(0, y, z);
        for (int x = 0; x < X; ++x) env.h[std::size_t(x)] = f.d2[row + std::size_t(x)];
        env.run(X, f.s2[0], &g[row], win.data());
        for (int x = 0; x < X; ++x) src[row + std::size_t(x)] = win[std::size_t(x)] < 0 ? 0 : std::uint32_t(row + std::size_t(win[std::size_t(x)]));
      }
  });
  // Passes y and z: the power of the best site of each line, through a column buffer.
  auto column_pass = [&](int axis) {
    const int n = axis == 1 ? Y : Z, outer = axis == 1 ? Z : Y;
    const std::size_t stride = axis == 1 ? std::size_t(X) : std::size_t(X) * Y;
    tbb::parallel_for(tbb::blocked_range<int>(0, outer), [&](const tbb::blocked_range<int>& r) {
      progress.check();
      UpperEnvelope env;
      env.resize(n);
      std::vector<double> out(static_cast<std::size_t>(n));
      std::vector<int> win(static_cast<std::size_t>(n));
      std::vector<std::uint32_t> s(static_cast<std::size_t>(n));
      for (int o = r.begin(); o < r.end(); ++o)
        for (int x = 0; x < X; ++x) {
          const std::size_t base = axis == 1 ? f.index(x, 0, o) : f.index(x, o, 0);
          bool any = false;
          for (int t = 0; t < n; ++t) {
            env.h[std::size_t(t)] = g[base + std::size_t(t) * stride];
            s[std::size_t(t)] = src[base + std::size_t(t) * stride];
            any |= env.h[std::size_t(t)] > 0;
          }
          if (!any) continue;
          env.run(n, f.s2[std::size_t(axis)], out.data(), win.data());
          for (int t = 0; t < n; ++t) {
            g[base + std::size_t(t) * stride] = out[std::size_t(t)];
            src[base + std::size_t(t) * stride] = win[std::size_t(t)] < 0 ? 0 : s[std::size_t(win[std::size_t(t)])];
          }
        }
    });
  };
  column_pass(1);
  progress.update("medial axis", 0.6);
  column_pass(2);
  // Every object voxel flags the centre that wins at it.
  for (std::size_t i = 0; i < N; ++i)
    if (f.d2[i] > 0 && g[i] > 0) keep[src[i]] = 1;
  progress.update("medial axis", 1.0);
  if (winners) *winners = std::move(src);
  return keep;
}

double EuclideanField::at2(int i, int j, int k) const {
  i -= offset[0], j -= offset[1], k -= offset[2];
  if (i < 0 || j < 0 || k < 0 || i >= dims[0] || j >= dims[1] || k >= dims[2]) return 0;
  return d2[index(i, j, k)];
}

Grid<float> EuclideanField::to_grid() const {
  Grid<float> out(grid, 0.0f);
  if (d2.empty()) return out;
  tbb::parallel_for(1, dims[2] - 1, [&](int z) {
    for (int y = 1; y < dims[1] - 1; ++y)
      for (int x = 1; x < dims[0] - 1; ++x)
        out(x + offset[0], y + offset[1], z + offset[2]) = float(std::sqrt(d2[index(x, y, z)]));
  });
  return out;
}

EuclideanField euclidean_field(const Mask& mask, Progress& progress) {
  mask.geometry().validate();
  EuclideanField f;
  f.grid = mask.geometry();
  f.s2 = squared_spacing(f.grid.spacing);
  const auto box = bounding_box(mask);
  if (!box) return f;
  const Box3& b = *box;
  f.offset = {b.lo[0] - 1, b.lo[1] - 1, b.lo[2] - 1};
  f.dims = {b.hi[0] - b.lo[0] + 3, b.hi[1] - b.lo[1] + 3, b.hi[2] - b.lo[2] + 3};
  const int X = f.dims[0], Y = f.dims[1], Z = f.dims[2];
  f.d2.resize(std::size_t(X) * std::size_t(Y) * std::size_t(Z));
  double* d = f.d2.data();
  const double sx = f.s2[0];
  // Pass x: squared distance to the nearest background voxel of the row (the pad is background).
  tbb::parallel_for(tbb::blocked_range<int>(0, Z), [&](const tbb::blocked_range<int>& r) {
    progress.check();
    std::vector<int> dist(static_cast<std::size_t>(X));
    for (int z = r.begin(); z < r.end(); ++z)
      for (int y = 0; y < Y; ++y) {
        double* row = d + (std::size_t(z) * Y + y) * X;
        const bool border = z == 0 || y == 0 || z == Z - 1 || y == Y - 1;
        if (border) {
          std::memset(row, 0, sizeof(double) * std::size_t(X));
          continue;
        }
        // The stored row is the mask's row between two pad voxels (background, 0).
        row[0] = row[X - 1] = 0;
        edt_row(&mask(b.lo[0], y + f.offset[1], z + f.offset[2]), X - 2, sx, dist.data(), row + 1);
      }
  });
  progress.update("distance", 1.0 / 3);
  // Passes y and z: blocks of 8 neighbouring x columns are gathered into contiguous lines (full
  // cache lines from each row), enveloped, and scattered back.
  auto column_pass = [&](int axis) {
    const int n = axis == 1 ? Y : Z, outer = axis == 1 ? Z : Y;
    const std::size_t stride = axis == 1 ? std::size_t(X) : std::size_t(X) * Y;
    constexpr int B = 8;
    tbb::parallel_for(tbb::blocked_range<int>(1, outer - 1), [&](const tbb::blocked_range<int>& r) {
      progress.check();
      Envelope env;
      env.resize(n);
      std::vector<double> in(std::size_t(B) * n), res(std::size_t(B) * n);
      for (int o = r.begin(); o < r.end(); ++o)
        for (int x0 = 1; x0 < X - 1; x0 += B) {
          const int w = std::min(B, X - 1 - x0);
          double* base = d + (axis == 1 ? std::size_t(o) * X * Y : std::size_t(o) * X) + std::size_t(x0);
          bool any[B] = {};
          for (int t = 0; t < n; ++t) {
            const double* src = base + std::size_t(t) * stride;
            for (int c = 0; c < w; ++c) {
              in[std::size_t(c) * n + std::size_t(t)] = src[c];
              any[c] |= src[c] != 0;
            }
          }
          for (int c = 0; c < w; ++c) {
            double* out = &res[std::size_t(c) * n];
            if (!any[c]) {
              std::fill(out, out + n, 0.0);
              continue;
            }
            env.run(n, f.s2[std::size_t(axis)], &in[std::size_t(c) * n], out, 1);
          }
          for (int t = 0; t < n; ++t) {
            double* dst = base + std::size_t(t) * stride;
            for (int c = 0; c < w; ++c) dst[c] = res[std::size_t(c) * n + std::size_t(t)];
          }
        }
    });
  };
  column_pass(1);
  progress.update("distance", 2.0 / 3);
  column_pass(2);
  progress.update("distance", 1.0);
  return f;
}

namespace {

// The direct EDT writes into its float32 output only. Between the passes each voxel of that
// output holds a code instead of a float: after pass x the steps dx along the row to its nearest
// background voxel, after pass y the pair (dx, dy) of the site that wins in its xy-plane. The
// squared distance s2x dx^2 + s2y dy^2 is rebuilt from the pair by the same expression the field
// stores, so pass z sees exactly the values euclidean_field's pass z sees. Codes are moved with
// memcpy (they are not floats); code 0 is background, whose float 0.0f has the same bits.
inline std::uint32_t load_code(const float* p) {
  std::uint32_t u;
  std::memcpy(&u, p, sizeof u);
  return u;
}
inline void store_code(float* p, std::uint32_t u) { std::memcpy(p, &u, sizeof u); }
// The chunked driver keeps the codes in an array of their own (edt_codes_xy, edt_z_from_codes).
inline std::uint32_t load_code(const std::uint32_t* p) { return *p; }
inline void store_code(std::uint32_t* p, std::uint32_t u) { *p = u; }
// squared_distance() of the code's offset: (s2x dx^2 + s2y dy^2) + 0, the field's pass-y value.
inline double code_d2(std::uint32_t c, const SquaredSpacing& s2) {
  return squared_distance(s2, long(c & 0xffffu), long(c >> 16), 0);
}

constexpr int kLanes = 16;  // x columns gathered per block: one 64-byte line of each row

// Passes x and y of one xy-plane (z fixed), the codes written into `plane` (the output's plane, or
// an array of codes).
struct PlaneXY {
  int X, Y;
  double s2x, s2y;
  Envelope env;
  std::vector<int> dist;
  std::vector<double> in;         // kLanes lines of Y + 2 samples (a background pad at each end)
  std::vector<std::uint16_t> dx;  // the same lines' steps along x
  PlaneXY(int X_, int Y_, double sx, double sy) : X(X_), Y(Y_), s2x(sx), s2y(sy), dist(std::size_t(X_)) {
    env.resize(Y + 2);
    in.assign(std::size_t(kLanes) * std::size_t(Y + 2), 0.0);
    dx.assign(std::size_t(kLanes) * std::size_t(Y + 2), 0);
  }
  template <class Code>
  void run(const std::uint8_t* mask, Code* plane) {
    const int n = Y + 2;
    int first = 0;  // the first row with object
    while (first < Y && first_nonzero(mask + std::size_t(first) * std::size_t(X), X) == X) ++first;
    if (first == Y) {  // no object in the plane: every code is 0
      std::memset(static_cast<void*>(plane), 0, std::size_t(X) * std::size_t(Y) * sizeof(Code));
      return;
    }
    for (int y = 0; y < Y; ++y) {
      const std::uint8_t* m = mask + std::size_t(y) * std::size_t(X);
      row_steps(m, X, dist.data());
      Code* row = plane + std::size_t(y) * std::size_t(X);
      for (int x = 0; x < X; ++x) store_code(row + x, std::uint32_t(dist[std::size_t(x)]));
    }
    for (int x0 = 0; x0 < X; x0 += kLanes) {
      const int w = std::min(kLanes, X - x0);
      bool any[kLanes] = {};
      for (int y = 0; y < Y; ++y) {
        const Code* src = plane + std::size_t(y) * std::size_t(X) + std::size_t(x0);
        for (int c = 0; c < w; ++c) {
          const std::uint32_t d = load_code(src + c);
          const std::size_t at = std::size_t(c) * std::size_t(n) + std::size_t(y) + 1;
          dx[at] = std::uint16_t(d);
          in[at] = s2x * double(d * std::uint64_t(d));
          any[c] |= d != 0;
        }
      }
      for (int c = 0; c < w; ++c) {
        if (!any[c]) continue;  // no object in this column: its codes stay 0
        const double* f = &in[std::size_t(c) * std::size_t(n)];
        const std::uint16_t* ddx = &dx[std::size_t(c) * std::size_t(n)];
        Code* col = plane + std::size_t(x0 + c);
        env.run_with_site(n, s2y, f, [&](int t, double, int q) {
          if (t == 0 || t == n - 1) return;
          const std::uint32_t dy = std::uint32_t(std::abs(t - q));
          store_code(col + std::size_t(t - 1) * std::size_t(X), f[std::size_t(t)] == 0 ? 0u : ddx[std::size_t(q)] | (dy << 16));
        });
      }
    }
  }
};


// Pass z over whole z columns: kLanes neighbouring columns gathered into contiguous lines of
// code_d2(code), enveloped into a buffer, and written back a z-plane row at a time (one cache line
// of each plane, written whole) as put(d2): the plane stride is often a large power of two, and
// writing the lanes one column at a time would miss the cache on each voxel. Groups of columns
// with no object are skipped: `out` must hold zeros there (the codes' own array, in place: code
// 0 has the bits of 0.0f). `row(z, y)` points at the codes of row y of plane z (x = 0, x fastest);
// they may be `out` itself: a group is read whole before it is written.
struct PassZ {
  int X, Y, Z;
  SquaredSpacing s2;
  Envelope env;
  std::vector<double> in, res;
  PassZ(int X_, int Y_, int Z_, const SquaredSpacing& s) : X(X_), Y(Y_), Z(Z_), s2(s) {
    env.resize(Z + 2);
    in.assign(std::size_t(kLanes) * std::size_t(Z + 2), 0.0);
    res.assign(std::size_t(kLanes) * std::size_t(Z + 2), 0.0);
  }
  template <class Row, class Out, class Put>
  void run(const Row& row, Out* out, int y0, int y1, const Put& put) {
    const int n = Z + 2;
    const std::size_t plane = std::size_t(X) * std::size_t(Y);
    for (int y = y0; y < y1; ++y)
      for (int x0 = 0; x0 < X; x0 += kLanes) {
        const int w = std::min(kLanes, X - x0);
        const std::size_t base = std::size_t(y) * std::size_t(X) + std::size_t(x0);
        bool any[kLanes] = {};
        for (int z = 0; z < Z; ++z) {
          const auto* src = row(z, y) + x0;
          for (int c = 0; c < w; ++c) {
            const std::uint32_t code = load_code(src + c);
            in[std::size_t(c) * std::size_t(n) + std::size_t(z) + 1] = code_d2(code, s2);
            any[c] |= code != 0;
          }
        }
        bool some = false;
        for (int c = 0; c < w; ++c) {
          double* r = &res[std::size_t(c) * std::size_t(n)];
          if (!any[c]) {
            std::fill(r, r + n, 0.0);
            continue;
          }
          some = true;
          env.run(n, s2[2], &in[std::size_t(c) * std::size_t(n)], r, 1);
        }
        if (!some) continue;  // all background: out holds zeros there
        for (int z = 0; z < Z; ++z) {
          Out* dst = out + base + std::size_t(z) * plane;
          for (int c = 0; c < w; ++c) dst[c] = put(res[std::size_t(c) * std::size_t(n) + std::size_t(z) + 1]);
        }
      }
  }
};

}  // namespace

Grid<float> euclidean_distance(const Mask& mask, Progress& progress) {
  const Geometry& g = mask.geometry();
  g.validate();
  const int X = g.dims[0], Y = g.dims[1], Z = g.dims[2];
  // The codes hold dx and dy in 16 bits each: longer rows and columns take the field's path.
  if (X > 65533 || Y > 65533) return euclidean_field(mask, progress).to_grid();
  Grid<float> out(g, Grid<float>::Uninitialized{});
  if (out.size() == 0) return out;
  const SquaredSpacing s2 = squared_spacing(g.spacing);
  float* o = out.data();
  const std::size_t plane = std::size_t(X) * std::size_t(Y);
  // Passes x and y, one xy-plane at a time while it is in cache.
  tbb::parallel_for(tbb::blocked_range<int>(0, Z), [&](const tbb::blocked_range<int>& r) {
    progress.check();
    PlaneXY p(X, Y, s2[0], s2[1]);
    for (int z = r.begin(); z < r.end(); ++z) p.run(mask.data() + std::size_t(z) * plane, o + std::size_t(z) * plane);
  });
  progress.update("distance", 0.5);
  // Pass z, in place: the codes become float(sqrt(d2)), to_grid()'s rounding of the field's value.
  tbb::parallel_for(tbb::blocked_range<int>(0, Y), [&](const tbb::blocked_range<int>& r) {
    progress.check();
    PassZ z(X, Y, Z, s2);
    auto row = [o, plane, X](int zz, int y) -> const float* { return o + std::size_t(zz) * plane + std::size_t(y) * std::size_t(X); };
    z.run(row, o, r.begin(), r.end(), [](double d2) { return float(std::sqrt(d2)); });
  });
  progress.update("distance", 1.0);
  return out;
}

void edt_codes_xy(const Index3& dims, const std::uint8_t* mask, const SquaredSpacing& s2, std::uint32_t* codes) {
  const int X = dims[0], Y = dims[1], Z = dims[2];
  if (X > 65533 || Y > 65533) throw InvalidArgument("edt_codes_xy: rows and columns of at most 65,533 voxels");
  const std::size_t plane = std::size_t(X) * std::size_t(Y);
  if (plane == 0) return;
  PlaneXY p(X, Y, s2[0], s2[1]);
  for (int z = 0; z < Z; ++z) p.run(mask + std::size_t(z) * plane, codes + std::size_t(z) * plane);
}

namespace {

template <class Out, class Put>
void z_from_slabs(const Index3& dims, const std::vector<CodeSlab>& slabs, const SquaredSpacing& s2, Out* out, const Put& put) {
  // Each plane's codes: the slab that holds it, and that slab's strides.
  std::vector<const CodeSlab*> of(std::size_t(std::max(dims[2], 0)), nullptr);
  int z = 0;
  for (const CodeSlab& sl : slabs)
    for (int k = 0; k < sl.nz; ++k, ++z) {
      if (z >= dims[2]) throw InvalidArgument("edt_z_from_codes: the slabs hold more planes than the columns");
      of[std::size_t(z)] = &sl;
    }
  if (z != dims[2]) throw InvalidArgument("edt_z_from_codes: the slabs hold fewer planes than the columns");
  std::vector<int> first(of.size());  // the plane's index within its slab
  for (std::size_t k = 0, at = 0; k < of.size(); ++k) {
    if (k > 0 && of[k] != of[k - 1]) at = k;
    first[k] = int(k - at);
  }
  std::memset(out, 0, sizeof(Out) * std::size_t(dims[0]) * std::size_t(dims[1]) * std::size_t(dims[2]));
  auto row = [&](int zz, int y) {
    const CodeSlab& sl = *of[std::size_t(zz)];
    return sl.data + std::ptrdiff_t(first[std::size_t(zz)]) * sl.stride_z + std::ptrdiff_t(y) * sl.stride_y;
  };
  PassZ p(dims[0], dims[1], dims[2], s2);
  p.run(row, out, 0, dims[1], put);
}

}  // namespace

void edt_z_from_codes(const Index3& dims, const std::vector<CodeSlab>& slabs, const SquaredSpacing& s2, float* out) {
  z_from_slabs(dims, slabs, s2, out, [](double d2) { return float(std::sqrt(d2)); });
}

void edt_z_from_codes(const Index3& dims, const std::vector<CodeSlab>& slabs, const SquaredSpacing& s2, double* d2) {
  z_from_slabs(dims, slabs, s2, d2, [](double v) { return v; });
}

void edt_z_from_codes(const Index3& dims, const std::uint32_t* codes, const SquaredSpacing& s2, float* out) {
  const std::ptrdiff_t sy = dims[0], sz = std::ptrdiff_t(dims[0]) * dims[1];
  edt_z_from_codes(dims, {CodeSlab{codes, dims[2], sy, sz}}, s2, out);
}

void edt_z_from_codes(const Index3& dims, const std::uint32_t* codes, const SquaredSpacing& s2, double* d2) {
  const std::ptrdiff_t sy = dims[0], sz = std::ptrdiff_t(dims[0]) * dims[1];
  edt_z_from_codes(dims, {CodeSlab{codes, dims[2], sy, sz}}, s2, d2);
}

void edt_pass_x(const Index3& dims, const std::uint8_t* mask, double s2x, double* out) {
  const int X = dims[0];
  const std::size_t rows = std::size_t(dims[1]) * std::size_t(dims[2]);
  std::vector<int> dist(static_cast<std::size_t>(X));
  for (std::size_t r = 0; r < rows; ++r) edt_row(mask + r * std::size_t(X), X, s2x, dist.data(), out + r * std::size_t(X));
}

void edt_pass_line(const Index3& dims, int axis, double s2, double* d2) {
  if (axis != 1 && axis != 2) throw InvalidArgument("edt_pass_line: axis must be 1 (y) or 2 (z)");
  const int X = dims[0], Y = dims[1], Z = dims[2];
  const int n = axis == 1 ? Y : Z, outer = axis == 1 ? Z : Y;
  const std::size_t stride = axis == 1 ? std::size_t(X) : std::size_t(X) * std::size_t(Y);
  // Each line is enveloped with a background sample on either side, as in euclidean_field's box.
  Envelope env;
  env.resize(n + 2);
  std::vector<double> in(std::size_t(n) + 2, 0.0), res(std::size_t(n) + 2);
  for (int o = 0; o < outer; ++o)
    for (int x = 0; x < X; ++x) {
      double* base = d2 + (axis == 1 ? std::size_t(o) * X * Y : std::size_t(o) * X) + std::size_t(x);
      bool any = false;
      for (int t = 0; t < n; ++t) {
        in[std::size_t(t) + 1] = base[std::size_t(t) * stride];
        any |= in[std::size_t(t) + 1] != 0;
      }
      if (!any) continue;  // all background: stays 0
      env.run(n + 2, s2, in.data(), res.data(), 1);
      for (int t = 0; t < n; ++t) base[std::size_t(t) * stride] = res[std::size_t(t) + 1];
    }
}

void edt_finish(std::size_t n, const double* d2, float* out) {
  for (std::size_t i = 0; i < n; ++i) out[i] = float(std::sqrt(d2[i]));
}

}  // namespace voxrig
