// The neurite-like label map (see neurites.hpp).
#include "voxrig/generate/neurites.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <vector>

#include "voxrig/core/error.hpp"

namespace voxrig {

void NeuriteOptions::validate() const {
  if (size < 8 || size > 2048) throw InvalidArgument("a neurite map's size must be in [8, 2048]");
  if (cells < 1 || cells > (1 << 24)) throw InvalidArgument("the number of cells must be in [1, 16777216]");
}

namespace {

struct Tube {
  Vec3 a, b;
  double ra, rb;  // radius at a and at b, linear in between; a == b for a ball
  std::uint32_t label;
};

class Maker {
 public:
  Maker(const NeuriteOptions& o) : n_(o.size), rng_(o.seed) {}

  std::vector<Tube> cells(int count) {
    for (int c = 1; c <= count; ++c) cell(std::uint32_t(c));
    return std::move(tubes_);
  }

 private:
  double u() { return uni_(rng_); }
  double u(double lo, double hi) { return lo + (hi - lo) * u(); }
  Vec3 gauss() { return Vec3(normal_(rng_), normal_(rng_), normal_(rng_)); }
  Vec3 unit() {
    Vec3 v = gauss();
    while (v.norm() < 1e-6) v = gauss();
    return v.normalized();
  }
  bool outside(const Vec3& p, double margin) const {
    for (int a = 0; a < 3; ++a)
      if (p[a] < -margin || p[a] > n_ - 1 + margin) return true;
    return false;
  }

  void cell(std::uint32_t label) {
    const double n = n_;
    const double rmin = 1.5, rmax = std::clamp(n / 16, 2.0, 9.0);
    if (u() < 0.4) {
      const Vec3 c(u(-0.05 * n, 1.05 * n), u(-0.05 * n, 1.05 * n), u(-0.05 * n, 1.05 * n));
      const double rs = std::min(n / 8, u(12, 24));
      tubes_.push_back({c, c, rs, rs, label});
      const int k = 2 + int(u() * 3);
      for (int i = 0; i < k; ++i) {
        const Vec3 d = unit();
        neurite(c + d * (0.7 * rs), d, std::clamp(0.4 * rs, rmin, rmax), 60, 0, label);
      }
      return;
    }
    // A piece passing through: it starts on a face, heading inwards.
    const int axis = int(u() * 3) % 3;
    const bool high = u() < 0.5;
    Vec3 p(u(0, n - 1), u(0, n - 1), u(0, n - 1));
    p[axis] = high ? n - 1 : 0;
    Vec3 d = unit();
    d[axis] = (high ? -1 : 1) * (0.5 + std::abs(d[axis]));
    neurite(p, d.normalized(), u(rmin, rmax), 60, 0, label);
  }

  void neurite(Vec3 p, Vec3 d, double r, int segments, int depth, std::uint32_t label) {
    for (int s = 0; s < segments; ++s) {
      const double len = std::max(2.0, r * u(3, 5));
      d = (d + 0.3 * gauss()).normalized();
      const Vec3 e = p + d * len;
      const double re = std::max(1.2, r * 0.97);
      tubes_.push_back({p, e, r, re, label});
      if (u() < 0.3) spine(p + (e - p) * u(), d, r, label);
      if (depth < 3 && u() < 0.12) {
        // The child turns 30 to 70 degrees off, about a random axis across the parent.
        const Vec3 side = d.cross(unit()).normalized();
        const double turn = u(30, 70) * M_PI / 180;
        const Vec3 cd = (d * std::cos(turn) + side * std::sin(turn)).normalized();
        neurite(e, cd, std::max(1.2, 0.75 * re), std::max(1, (segments - s) * 3 / 5), depth + 1, label);
      }
      p = e, r = re;
      if (outside(p, r)) return;  // a cut end at a face
    }
  }

  void spine(const Vec3& at, const Vec3& d, double r, std::uint32_t label) {
    const Vec3 across = d.cross(unit()).normalized();
    const Vec3 base = at + across * (0.5 * r), tip = at + across * (r + u(3, 7));
    tubes_.push_back({base, tip, 1.0, 1.0, label});
    const double head = u(1.5, 2.0);
    tubes_.push_back({tip, tip, head, head, label});
  }

  int n_;
  std::mt19937_64 rng_;
  std::uniform_real_distribution<double> uni_{0.0, 1.0};
  std::normal_distribution<double> normal_{0.0, 1.0};
  std::vector<Tube> tubes_;
};

}  // namespace

Grid<std::uint32_t> generate_neurites(const NeuriteOptions& opt) {
  opt.validate();
  const int n = opt.size;
  const std::vector<Tube> tubes = Maker(opt).cells(opt.cells);
  Geometry g;
  g.dims = {n, n, n};
  Grid<std::uint32_t> out(g, 0);
  // Per voxel, how deep in its tube it lies: 255 x distance / radius (255: none yet).
  std::vector<std::uint8_t> depth(g.voxel_count(), 255);
  constexpr int kSlab = 8;
  const int slabs = (n + kSlab - 1) / kSlab;
  std::vector<std::vector<std::uint32_t>> in_slab(static_cast<std::size_t>(slabs));
  std::vector<std::array<int, 6>> box(tubes.size());
  for (std::size_t t = 0; t < tubes.size(); ++t) {
    const Tube& c = tubes[t];
    const double r = std::max(c.ra, c.rb);
    auto& b = box[t];
    bool empty = false;
    for (int a = 0; a < 3; ++a) {
      b[std::size_t(a)] = std::max(0, int(std::ceil(std::min(c.a[a], c.b[a]) - r)));
      b[std::size_t(a + 3)] = std::min(n - 1, int(std::floor(std::max(c.a[a], c.b[a]) + r)));
      empty |= b[std::size_t(a)] > b[std::size_t(a + 3)];
    }
    if (empty) continue;
    for (int s = b[2] / kSlab; s <= b[5] / kSlab; ++s) in_slab[std::size_t(s)].push_back(std::uint32_t(t));
  }
  tbb::parallel_for(0, slabs, [&](int s) {
    const int z0 = s * kSlab, z1 = std::min(n - 1, z0 + kSlab - 1);
    for (const std::uint32_t t : in_slab[std::size_t(s)]) {
      const Tube& c = tubes[t];
      const auto& b = box[t];
      const Vec3 ab = c.b - c.a;
      const double ab2 = ab.squaredNorm();
      for (int z = std::max(z0, b[2]); z <= std::min(z1, b[5]); ++z)
        for (int y = b[1]; y <= b[4]; ++y)
          for (int x = b[0]; x <= b[3]; ++x) {
            const Vec3 p(x, y, z);
            const double f = ab2 > 0 ? std::clamp((p - c.a).dot(ab) / ab2, 0.0, 1.0) : 0.0;
            const double r = c.ra + f * (c.rb - c.ra);
            const double d2 = (p - (c.a + f * ab)).squaredNorm();
            if (d2 > r * r) continue;
            const std::size_t i = out.index(x, y, z);
            const auto q = std::uint8_t(std::min(254.0, 255.0 * std::sqrt(d2) / r));
            if (q < depth[i]) depth[i] = q, out.data()[i] = c.label;
          }
    }
  });
  return out;
}

}  // namespace voxrig
