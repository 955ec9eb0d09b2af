#include "voxrig/generate/shapes.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <random>
#include <cmath>

#include "voxrig/core/error.hpp"

namespace voxrig {

namespace {

struct Ellipsoid {
  Vec3 c, r;
};
struct Capsule {
  Vec3 a, b;
  double ra, rb;  // radius at a and at b (linear in between)
};

struct Shape {
  std::vector<Ellipsoid> ellipsoids;
  std::vector<Capsule> capsules;
};

bool inside(const Ellipsoid& e, const Vec3& p) {
  return (p - e.c).cwiseQuotient(e.r).squaredNorm() <= 1.0;
}

bool inside(const Capsule& c, const Vec3& p) {
  const Vec3 ab = c.b - c.a;
  const double t = std::clamp((p - c.a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
  const double r = c.ra + t * (c.rb - c.ra);
  return (p - (c.a + t * ab)).squaredNorm() <= r * r;
}

struct Bounds {
  int lo[3], hi[3];
};

Bounds bounds(const Geometry& g, const Vec3& lo, const Vec3& hi) {
  Bounds b;
  for (int a = 0; a < 3; ++a) {
    b.lo[a] = std::max(0, int(std::floor(lo[a])));
    b.hi[a] = std::min(g.dims[a] - 1, int(std::ceil(hi[a])));
  }
  return b;
}

// Each primitive is tested only over its own bounding box; slices run in parallel.
Mask rasterise(const Geometry& g, const Shape& s) {
  Mask m(g, 0);
  std::vector<Bounds> eb, cb;
  for (const auto& e : s.ellipsoids) eb.push_back(bounds(g, e.c - e.r, e.c + e.r));
  for (const auto& c : s.capsules) {
    const double r = std::max(c.ra, c.rb);
    const Vec3 rr(r, r, r);
    cb.push_back(bounds(g, c.a.cwiseMin(c.b) - rr, c.a.cwiseMax(c.b) + rr));
  }
  auto fill = [&](int k, const Bounds& b, auto&& test) {
    if (k < b.lo[2] || k > b.hi[2]) return;
    for (int j = b.lo[1]; j <= b.hi[1]; ++j)
      for (int i = b.lo[0]; i <= b.hi[0]; ++i)
        if (test(Vec3(i, j, k))) m(i, j, k) = 1;
  };
  tbb::parallel_for(0, g.dims[2], [&](int k) {
    for (std::size_t e = 0; e < eb.size(); ++e)
      fill(k, eb[e], [&](const Vec3& p) { return inside(s.ellipsoids[e], p); });
    for (std::size_t c = 0; c < cb.size(); ++c)
      fill(k, cb[c], [&](const Vec3& p) { return inside(s.capsules[c], p); });
  });
  return m;
}

Geometry cube(int nx, int ny, int nz) {
  Geometry g;
  g.dims = {nx, ny, nz};
  return g;
}

}  // namespace

Insect generate_insect() {
  Shape s;
  const double cy = 63.5;  // mid-plane between voxels 63 and 64: left and right are mirror images
  const double bz = 72.0;
  s.ellipsoids.push_back({Vec3(38, cy, bz), Vec3(30, 17, 15)});     // abdomen
  s.ellipsoids.push_back({Vec3(74, cy, bz + 1), Vec3(14, 12, 11)});  // thorax
  s.ellipsoids.push_back({Vec3(96, cy, bz + 3), Vec3(10, 9, 8.5)});   // head
  Insect out;
  const char* rows[3] = {"hind", "middle", "front"};
  const double hip_x[3] = {64, 74, 84};
  const double spread_x[3] = {-14, 0, 14};
  for (int side = 0; side < 2; ++side) {
    const double sy = side == 0 ? 1.0 : -1.0;  // left is +y
    for (int r = 0; r < 3; ++r) {
      InsectLeg leg;
      leg.name = std::string(rows[r]) + (side == 0 ? "_left" : "_right");
      leg.hip = Vec3(hip_x[r], cy + sy * 9, bz - 5);
      leg.knee = Vec3(hip_x[r] + 0.6 * spread_x[r], cy + sy * 33, bz + 2);
      leg.foot = Vec3(hip_x[r] + spread_x[r] * 1.5, cy + sy * 47, bz - 38);
      s.capsules.push_back({leg.hip, leg.knee, 3.6, 3.1});
      s.capsules.push_back({leg.knee, leg.foot, 3.1, 2.4});
      out.legs.push_back(leg);
    }
  }
  for (int side = 0; side < 2; ++side) {
    const double sy = side == 0 ? 1.0 : -1.0;
    const Vec3 a(103, cy + sy * 3, bz + 7), b(112, cy + sy * 9, bz + 19), c(120, cy + sy * 18, bz + 24);
    s.capsules.push_back({a, b, 1.5, 1.3});
    s.capsules.push_back({b, c, 1.3, 1.1});
  }
  // Front legs first: the demo rigs front_left.
  std::stable_sort(out.legs.begin(), out.legs.end(), [](const InsectLeg& x, const InsectLeg& y) {
    return x.hip.x() > y.hip.x();
  });
  out.mask = rasterise(cube(128, 128, 128), s);
  return out;
}

Figure generate_figure(std::uint32_t seed) {
  Shape s;
  Figure out;
  const double cx = 63.5, cy = 47.5;
  const Vec3 pelvis(cx, cy, 62), chest(cx, cy, 100), head(cx, cy, 124);
  s.capsules.push_back({pelvis, chest, 12, 11});     // torso
  s.capsules.push_back({chest, head, 5, 5});         // neck
  s.ellipsoids.push_back({head, Vec3(9, 9, 10)});    // head
  out.joints.push_back({"head", "end", head + Vec3(0, 0, 10), 9});
  for (int side = 0; side < 2; ++side) {
    const double sx = side == 0 ? 1.0 : -1.0;  // left is +x (LPS)
    const std::string lr = side == 0 ? "_left" : "_right";
    const Vec3 shoulder(cx + sx * 16, cy, 97), elbow(cx + sx * 34, cy, 76), hand(cx + sx * 36, cy - 26, 70);
    s.capsules.push_back({shoulder, elbow, 5.5, 5});
    s.capsules.push_back({elbow, hand, 4.6, 4});
    out.joints.push_back({"elbow" + lr, "bend", elbow, 5});
    out.joints.push_back({"hand" + lr, "end", hand, 4});
    const Vec3 hip(cx + sx * 7, cy, 58), knee(cx + sx * 9, cy - 12, 33), foot(cx + sx * 9, cy + 6, 9);
    s.capsules.push_back({hip, knee, 7, 6});
    s.capsules.push_back({knee, foot, 5.6, 4.8});
    out.joints.push_back({"knee" + lr, "bend", knee, 6});
    out.joints.push_back({"foot" + lr, "end", foot, 4.8});
  }
  // Segmentation noise: small bumps on the surface and dents into it, seeded.
  std::uint64_t state = 0x9e3779b97f4a7c15ULL ^ seed;
  auto uni = [&] {
    state ^= state << 13, state ^= state >> 7, state ^= state << 17;
    return double(state >> 11) / double(1ULL << 53);
  };
  auto surface_point = [&](double depth, double& radius_out) {
    const Capsule& c = s.capsules[std::size_t(uni() * double(s.capsules.size())) % s.capsules.size()];
    const double t = 0.15 + 0.7 * uni();
    const Vec3 axis = (c.b - c.a).normalized();
    Vec3 any = std::abs(axis.z()) < 0.9 ? Vec3::UnitZ() : Vec3::UnitX();
    const Vec3 u = axis.cross(any).normalized(), v = axis.cross(u);
    const double ang = 2 * 3.141592653589793 * uni();
    const double r = c.ra + t * (c.rb - c.ra);
    radius_out = r;
    return Vec3(c.a + t * (c.b - c.a) + (r + depth) * (std::cos(ang) * u + std::sin(ang) * v));
  };
  std::vector<Ellipsoid> dents;
  for (int i = 0; i < 24; ++i) {
    double r = 0;
    const double size = 1.2 + 1.3 * uni();
    const Vec3 p = surface_point(0.3 * size, r);
    s.ellipsoids.push_back({p, Vec3(size, size, size)});
  }
  for (int i = 0; i < 16; ++i) {
    double r = 0;
    const double size = 1.5 + 1.5 * uni();
    const Vec3 p = surface_point(0.4 * size, r);
    if (size < 0.6 * r) dents.push_back({p, Vec3(size, size, size)});
  }
  Geometry g = cube(128, 96, 140);
  out.mask = rasterise(g, s);
  for (const Ellipsoid& d : dents) {
    const Bounds b = bounds(g, d.c - d.r, d.c + d.r);
    for (int k = b.lo[2]; k <= b.hi[2]; ++k)
      for (int j = b.lo[1]; j <= b.hi[1]; ++j)
        for (int i = b.lo[0]; i <= b.hi[0]; ++i)
          if (inside(d, Vec3(i, j, k))) out.mask(i, j, k) = 0;
  }
  return out;
}

Mask generate_ellipsoid() {
  Shape s;
  s.ellipsoids.push_back({Vec3(47.5, 31.5, 31.5), Vec3(40, 24, 20)});
  return rasterise(cube(96, 64, 64), s);
}

Mask generate_trachea() {
  Shape s;
  const double cx = 255.5, cy = 255.5;
  const Vec3 top(cx, cy, 178), carina(cx, cy, 64);
  s.capsules.push_back({top, carina, 11, 11});
  for (int side = 0; side < 2; ++side) {
    const double sx = side == 0 ? 1.0 : -1.0;
    const Vec3 p1(cx + sx * 58, cy + 2, 42), p2(cx + sx * 118, cy - 6, 24), p3(cx + sx * 168, cy - 16, 10);
    s.capsules.push_back({carina, p1, 8.6, 8});
    s.capsules.push_back({p1, p2, 8, 8});
    s.capsules.push_back({p2, p3, 8, 7.4});
  }
  Geometry g = cube(512, 512, 181);
  g.spacing = {1.0, 1.0, 1.0};
  return rasterise(g, s);
}

Grid<float> generate_phantom(int n) {
  Grid<float> g(cube(n, n, n), 0.0f);
  const double c = (n - 1) / 2.0, s = n / 256.0;
  // Smooth indicator of an ellipsoid (a ramp about 3 voxels wide at its boundary).
  auto inside = [&](const Vec3& p, const Vec3& ctr, const Vec3& r) {
    const double q = (p - ctr).cwiseQuotient(r).norm();
    return std::clamp(0.5 - (q - 1.0) * r.minCoeff() / 3.0, 0.0, 1.0);
  };
  auto tube = [&](const Vec3& p, const Vec3& a, const Vec3& b, double r) {
    const Vec3 ab = b - a;
    const double t = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
    return std::clamp(0.5 - ((p - (a + t * ab)).norm() - r) / 3.0, 0.0, 1.0);
  };
  const Vec3 C(c, c, c);
  tbb::parallel_for(0, n, [&](int k) {
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const Vec3 p(i, j, k);
        const double outer = inside(p, C, Vec3(112, 94, 104) * s);
        const double inner = inside(p, C, Vec3(102, 84, 94) * s);
        // Shell ("bone") whose density varies around the head; soft tissue inside.
        const double ang = std::atan2(j - c, i - c);
        double v = (outer - inner) * (650 + 300 * std::sin(2 * ang) * std::cos((k - c) / (60 * s)));
        v += inner * (140 + 30 * std::sin(i * 0.19) * std::sin(j * 0.23) * std::sin(k * 0.17));
        v -= inner * 130 * inside(p, C + Vec3(0, 0, 15) * s, Vec3(34, 14, 20) * s);  // ventricle
        v += 1150 * tube(p, C + Vec3(0, 45, -110) * s, C + Vec3(0, 30, -20) * s, 9 * s);  // spine
        v += 500 * inner * inside(p, C + Vec3(-45, -30, 10) * s, Vec3(14, 14, 14) * s);
        v += 800 * inner * inside(p, C + Vec3(40, -35, -25) * s, Vec3(10, 10, 18) * s);
        v += 350 * inner * tube(p, C + Vec3(-60, 20, -50) * s, C + Vec3(50, 10, 40) * s, 4 * s);  // vessel
        g(i, j, k) = float(std::max(0.0, v));
      }
  });
  return g;
}

Grid<std::uint16_t> generate_labels(int n, int cells, std::uint32_t seed) {
  if (n < 1 || n > 2048) throw InvalidArgument("a label map's size must be in [1, 2048]");
  const std::size_t total = std::size_t(n) * std::size_t(n) * std::size_t(n);
  if (cells < 1 || cells > 65535 || std::size_t(cells) > total)
    throw InvalidArgument("the number of cells must be in [1, 65535] and at most the voxels");
  Geometry g;
  g.dims = {n, n, n};
  Grid<std::uint16_t> out(g, 0);
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<std::size_t> pick(0, total - 1);
  std::vector<std::uint32_t> front, next;
  for (int c = 1; c <= cells;) {
    const std::size_t at = pick(rng);
    if (out.data()[at]) continue;
    out.data()[at] = std::uint16_t(c++);
    front.push_back(std::uint32_t(at));
  }
  const std::size_t nx = std::size_t(n), plane = nx * nx;
  while (!front.empty()) {
    next.clear();
    for (const std::uint32_t v : front) {
      const std::size_t i = v % nx, j = (v / nx) % nx, k = v / plane;
      const std::uint16_t l = out.data()[v];
      auto visit = [&](std::size_t w) {
        if (!out.data()[w]) out.data()[w] = l, next.push_back(std::uint32_t(w));
      };
      if (i > 0) visit(v - 1);
      if (i + 1 < nx) visit(v + 1);
      if (j > 0) visit(v - nx);
      if (j + 1 < nx) visit(v + nx);
      if (k > 0) visit(v - plane);
      if (k + 1 < nx) visit(v + plane);
    }
    front.swap(next);
  }
  return out;
}

const std::vector<std::string>& generator_names() {
  static const std::vector<std::string> n{"insect", "ellipsoid", "trachea", "figure", "phantom", "labels"};
  return n;
}

Mask generate(const std::string& name) {
  if (name == "insect") return generate_insect().mask;
  if (name == "ellipsoid") return generate_ellipsoid();
  if (name == "trachea") return generate_trachea();
  if (name == "figure") return generate_figure().mask;
  throw InvalidArgument("unknown volume '" + name + "' (use insect, ellipsoid, trachea or figure)");
}

}  // namespace voxrig
