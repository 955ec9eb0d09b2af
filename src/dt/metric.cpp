#include "voxrig/dt/metric.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <limits>

#include "voxrig/core/error.hpp"

namespace voxrig {

MetricKind parse_metric_kind(std::string_view name) {
  if (name == "chamfer") return MetricKind::chamfer;
  if (name == "euclidean") return MetricKind::euclidean;
  throw InvalidArgument("unknown metric '" + std::string(name) + "' (use chamfer or euclidean)");
}

namespace {
// The seven steps of the positive octant, in the order of octant_weights().
constexpr int kOctant[7][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 0}, {1, 0, 1}, {0, 1, 1}, {1, 1, 1}};
}  // namespace

ChamferWeights ChamferWeights::borgefors345() {
  ChamferWeights c;
  for (int dz = -1; dz <= 1; ++dz)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int l1 = std::abs(dx) + std::abs(dy) + std::abs(dz);
        c.w[std::size_t((dx + 1) + 3 * (dy + 1) + 9 * (dz + 1))] = l1 == 0 ? 0 : 2 + l1;
      }
  return c;
}

ChamferWeights ChamferWeights::for_spacing(const std::array<double, 3>& s) {
  for (double v : s)
    if (!std::isfinite(v) || v <= 0) throw InvalidData("spacing must be positive and finite");
  if (s[0] == s[1] && s[1] == s[2]) return borgefors345();
  const double m = std::min({s[0], s[1], s[2]});
  std::array<int, 7> o{};
  for (int k = 0; k < 7; ++k) {
    const double len = std::sqrt(std::pow(s[0] * kOctant[k][0], 2) + std::pow(s[1] * kOctant[k][1], 2) +
                                 std::pow(s[2] * kOctant[k][2], 2));
    const double w = std::round(3.0 * len / m);
    if (w > 4000) throw InvalidData("spacing ratio too large for a chamfer mask (use the Euclidean metric)");
    o[std::size_t(k)] = int(w);
  }
  return from_octant_weights(o);
}

ChamferWeights ChamferWeights::from_octant_weights(const std::array<int, 7>& o) {
  ChamferWeights c;
  for (int dz = -1; dz <= 1; ++dz)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int a = std::abs(dx), b = std::abs(dy), z = std::abs(dz);
        int v = 0;
        for (int k = 0; k < 7; ++k)
          if (kOctant[k][0] == a && kOctant[k][1] == b && kOctant[k][2] == z) v = o[std::size_t(k)];
        c.w[std::size_t((dx + 1) + 3 * (dy + 1) + 9 * (dz + 1))] = v;
      }
  return c;
}

std::array<int, 7> ChamferWeights::octant_weights() const {
  std::array<int, 7> o{};
  for (int k = 0; k < 7; ++k) o[std::size_t(k)] = (*this)(kOctant[k][0], kOctant[k][1], kOctant[k][2]);
  return o;
}

bool ChamferWeights::is345() const { return *this == borgefors345(); }

int ChamferWeights::max_weight() const { return *std::max_element(w.begin(), w.end()); }

double ChamferWeights::mean_step() const {
  int s = 0;
  for (int v : w) s += v;
  return s / 26.0;
}

ChamferNorm::ChamferNorm(const ChamferWeights& cw) {
  const auto o = cw.octant_weights();
  // Dual vertices of min w.n s.t. sum n_k v_k = d, n >= 0: y = w_B B^-1 for every basis B of
  // three steps that satisfies y . v_k <= w_k for all seven steps.
  for (int a = 0; a < 7; ++a)
    for (int b = a + 1; b < 7; ++b)
      for (int c = b + 1; c < 7; ++c) {
        Eigen::Matrix3d B;
        const int ids[3] = {a, b, c};
        Eigen::Vector3d wb;
        for (int r = 0; r < 3; ++r) {
          for (int col = 0; col < 3; ++col) B(r, col) = kOctant[ids[r]][col];
          wb[r] = o[std::size_t(ids[r])];
        }
        if (std::abs(B.determinant()) < 1e-9) continue;
        const Eigen::Vector3d y = B.fullPivLu().solve(wb);  // rows of B are the steps: B y = w_B
        bool feasible = true;
        for (int k = 0; k < 7 && feasible; ++k) {
          const double yv = y[0] * kOctant[k][0] + y[1] * kOctant[k][1] + y[2] * kOctant[k][2];
          feasible = yv <= o[std::size_t(k)] + 1e-9;
        }
        if (!feasible) continue;
        const std::array<double, 3> ya{y[0], y[1], y[2]};
        bool dup = false;
        for (const auto& e : y_)
          dup |= std::abs(e[0] - ya[0]) < 1e-12 && std::abs(e[1] - ya[1]) < 1e-12 && std::abs(e[2] - ya[2]) < 1e-12;
        if (!dup) y_.push_back(ya);
      }
  if (y_.empty()) throw InvalidData("chamfer weights do not define a norm");
}

double ChamferNorm::operator()(double dx, double dy, double dz) const {
  dx = std::abs(dx), dy = std::abs(dy), dz = std::abs(dz);
  double best = 0;
  for (const auto& y : y_) best = std::max(best, y[0] * dx + y[1] * dy + y[2] * dz);
  return best;
}

ChamferDistanceTable::ChamferDistanceTable(const ChamferWeights& cw, const Index3& ext) : ext_(ext) {
  const auto o = cw.octant_weights();
  const std::size_t X = std::size_t(ext[0]) + 1, Y = std::size_t(ext[1]) + 1, Z = std::size_t(ext[2]) + 1;
  n_.assign(X * Y * Z, std::numeric_limits<std::uint32_t>::max());
  n_[0] = 0;
  for (std::size_t z = 0; z < Z; ++z)
    for (std::size_t y = 0; y < Y; ++y)
      for (std::size_t x = 0; x < X; ++x) {
        std::uint32_t& v = n_[x + X * (y + Y * z)];
        for (int k = 0; k < 7; ++k) {
          const std::size_t a = std::size_t(kOctant[k][0]), b = std::size_t(kOctant[k][1]), c = std::size_t(kOctant[k][2]);
          if (x < a || y < b || z < c) continue;
          const std::uint32_t prev = n_[(x - a) + X * ((y - b) + Y * (z - c))];
          v = std::min(v, prev + std::uint32_t(o[std::size_t(k)]));
        }
      }
  attained_.assign(n_.begin(), n_.end());
  std::sort(attained_.begin(), attained_.end());
  attained_.erase(std::unique(attained_.begin(), attained_.end()), attained_.end());
}

int ChamferDistanceTable::largest_below(int r) const {
  auto it = std::lower_bound(attained_.begin(), attained_.end(), r);
  return it == attained_.begin() ? 0 : *(it - 1);
}

Metric Metric::chamfer345() { return Metric{}; }

Metric Metric::for_grid(MetricKind kind, const Geometry& g) {
  Metric m;
  m.kind = kind;
  m.spacing = g.spacing;
  if (kind == MetricKind::chamfer) {
    m.weights = ChamferWeights::for_spacing(g.spacing);
    m.spacing = {1, 1, 1};
  }
  return m;
}

std::string Metric::name() const {
  if (kind == MetricKind::euclidean) return "euclidean";
  return weights.is345() ? "chamfer345" : "chamfer";
}

std::string Metric::dt_unit() const { return kind == MetricKind::euclidean ? "mm" : "chamfer"; }

double Metric::unit_mm(const Geometry& g) const {
  if (kind == MetricKind::euclidean) return 1.0;
  return std::min({g.spacing[0], g.spacing[1], g.spacing[2]}) / 3.0;
}

double Metric::step_length(int dx, int dy, int dz) const {
  if (kind == MetricKind::chamfer) return weights(dx, dy, dz);
  return std::sqrt(std::pow(spacing[0] * dx, 2) + std::pow(spacing[1] * dy, 2) + std::pow(spacing[2] * dz, 2));
}

double Metric::max_thinness() const {
  double s = 0;
  for (int dz = -1; dz <= 1; ++dz)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) s += step_length(dx, dy, dz);
  return s / 26.0;
}

double Metric::default_thinness() const {
  if (kind == MetricKind::chamfer) return 2.0;
  return 2.0 / 3.0 * std::min({spacing[0], spacing[1], spacing[2]});
}

}  // namespace voxrig
