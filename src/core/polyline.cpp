#include "voxrig/core/polyline.hpp"

namespace voxrig {

namespace {
void split(const std::vector<Vec3>& p, std::size_t a, std::size_t b, double tol, std::vector<char>& keep) {
  if (b <= a + 1) return;
  const Vec3 ab = p[b] - p[a];
  const double L = ab.norm();
  double best = -1;
  std::size_t bi = a;
  for (std::size_t i = a + 1; i < b; ++i) {
    const double d = L > 1e-12 ? (p[i] - p[a]).cross(ab).norm() / L : (p[i] - p[a]).norm();
    if (d > best) best = d, bi = i;
  }
  if (best > tol) {
    keep[bi] = 1;
    split(p, a, bi, tol, keep);
    split(p, bi, b, tol, keep);
  }
}
}  // namespace

std::vector<char> douglas_peucker(const std::vector<Vec3>& points, double tolerance) {
  std::vector<char> keep(points.size(), 0);
  if (points.empty()) return keep;
  keep.front() = keep.back() = 1;
  split(points, 0, points.size() - 1, tolerance, keep);
  return keep;
}

}  // namespace voxrig
