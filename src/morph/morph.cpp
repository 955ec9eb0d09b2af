#include "voxrig/morph/morph.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "../core/json_util.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/regrow/reconstruct.hpp"

namespace voxrig {

namespace {

struct Moments {
  Vec3 mean = Vec3::Zero(), sd = Vec3::Ones();
};

Moments moments(const Mask& m) {
  Vec3 s = Vec3::Zero(), s2 = Vec3::Zero();
  double n = 0;
  for (int k = 0; k < m.nz(); ++k)
    for (int j = 0; j < m.ny(); ++j) {
      const std::uint8_t* r = &m(0, j, k);
      for (int i = 0; i < m.nx(); ++i)
        if (r[i]) {
          const Vec3 p(i, j, k);
          s += p, s2 += p.cwiseProduct(p), n += 1;
        }
    }
  Moments mo;
  if (n == 0) return mo;
  mo.mean = s / n;
  for (int a = 0; a < 3; ++a) mo.sd[a] = std::max(std::sqrt(std::max(0.0, s2[a] / n - mo.mean[a] * mo.mean[a])), 0.5);
  return mo;
}

// Nearest point by a k-d tree (median splits, exact search with pruning by the split plane);
// ties to the smaller index.
class Nearest {
 public:
  explicit Nearest(const std::vector<Vec3>& pts) : pts_(pts), idx_(pts.size()) {
    for (std::size_t i = 0; i < idx_.size(); ++i) idx_[i] = int(i);
    build(0, idx_.size(), 0);
  }
  int operator()(const Vec3& q) const {
    int best = -1;
    double bd = std::numeric_limits<double>::infinity();
    search(0, idx_.size(), 0, q, best, bd);
    return best;
  }

 private:
  void build(std::size_t lo, std::size_t hi, int axis) {
    if (hi - lo <= 8) return;
    const std::size_t mid = (lo + hi) / 2;
    std::nth_element(idx_.begin() + long(lo), idx_.begin() + long(mid), idx_.begin() + long(hi),
                     [&](int x, int y) { return pts_[std::size_t(x)][axis] < pts_[std::size_t(y)][axis]; });
    build(lo, mid, (axis + 1) % 3);
    build(mid + 1, hi, (axis + 1) % 3);
  }
  void consider(int i, const Vec3& q, int& best, double& bd) const {
    const double d = (pts_[std::size_t(i)] - q).squaredNorm();
    if (d < bd || (d == bd && i < best)) bd = d, best = i;
  }
  void search(std::size_t lo, std::size_t hi, int axis, const Vec3& q, int& best, double& bd) const {
    if (hi - lo <= 8) {
      for (std::size_t k = lo; k < hi; ++k) consider(idx_[k], q, best, bd);
      return;
    }
    const std::size_t mid = (lo + hi) / 2;
    const int m = idx_[mid];
    consider(m, q, best, bd);
    const double delta = q[axis] - pts_[std::size_t(m)][axis];
    const int next = (axis + 1) % 3;
    if (delta < 0) {
      search(lo, mid, next, q, best, bd);
      if (delta * delta <= bd) search(mid + 1, hi, next, q, best, bd);
    } else {
      search(mid + 1, hi, next, q, best, bd);
      if (delta * delta <= bd) search(lo, mid, next, q, best, bd);
    }
  }
  const std::vector<Vec3>& pts_;
  std::vector<int> idx_;
};

std::vector<Vec3> mapped(const SkeletonTree& t, const Moments& from, const Moments& to) {
  std::vector<Vec3> out;
  out.reserve(t.nodes.size());
  for (const auto& n : t.nodes) out.push_back(to.mean + (n.position - from.mean).cwiseQuotient(from.sd).cwiseProduct(to.sd));
  return out;
}

std::vector<Vec3> positions(const SkeletonTree& t) {
  std::vector<Vec3> out;
  out.reserve(t.nodes.size());
  for (const auto& n : t.nodes) out.push_back(n.position);
  return out;
}

}  // namespace

MorphPairing pair_nodes(SkeletonTree a, SkeletonTree b, const Mask& ma, const Mask& mb,
                        const std::vector<std::array<int, 2>>& user) {
  if (!(a.grid == b.grid))
    throw InvalidData("A and B are on different grids (" + std::to_string(a.grid.dims[0]) + "x" +
                      std::to_string(a.grid.dims[1]) + "x" + std::to_string(a.grid.dims[2]) + " against " +
                      std::to_string(b.grid.dims[0]) + "x" + std::to_string(b.grid.dims[1]) + "x" +
                      std::to_string(b.grid.dims[2]) + ", or another spacing, origin or direction): resample one onto the other first");
  if (!(a.metric == b.metric)) throw InvalidData("A and B have skeletons in different metrics");
  if (a.nodes.empty() || b.nodes.empty()) throw InvalidData("a morph needs a skeleton on both sides");
  MorphPairing p;
  std::vector<bool> a_done(a.nodes.size()), b_done(b.nodes.size());
  for (std::size_t i = 0; i < user.size(); ++i) {
    const auto& u = user[i];
    const std::string where = "correspondence pair " + std::to_string(i) + ": ";
    if (u[0] < 0 || std::size_t(u[0]) >= a.nodes.size())
      throw InvalidData(where + "A has no node " + std::to_string(u[0]) + " (its tree has " + std::to_string(a.nodes.size()) + ")");
    if (u[1] < 0 || std::size_t(u[1]) >= b.nodes.size())
      throw InvalidData(where + "B has no node " + std::to_string(u[1]) + " (its tree has " + std::to_string(b.nodes.size()) + ")");
    p.pairs.push_back(u);
    a_done[std::size_t(u[0])] = b_done[std::size_t(u[1])] = true;
  }
  p.user_pairs = user.size();
  const Moments mo_a = moments(ma), mo_b = moments(mb);
  const std::vector<Vec3> pa = positions(a), pb = positions(b);
  {
    const std::vector<Vec3> a_in_b = mapped(a, mo_a, mo_b);
    const Nearest nb(pb);
    for (std::size_t i = 0; i < a.nodes.size(); ++i)
      if (!a_done[i]) p.pairs.push_back({int(i), nb(a_in_b[i])});
  }
  {
    const std::vector<Vec3> b_in_a = mapped(b, mo_b, mo_a);
    const Nearest na(pa);
    for (std::size_t i = 0; i < b.nodes.size(); ++i)
      if (!b_done[i]) p.pairs.push_back({na(b_in_a[i]), int(i)});
  }
  std::sort(p.pairs.begin(), p.pairs.end());
  p.pairs.erase(std::unique(p.pairs.begin(), p.pairs.end()), p.pairs.end());
  p.a = std::move(a);
  p.b = std::move(b);
  return p;
}

Mask morph_frame(const MorphPairing& p, double t, Progress& progress) {
  if (!(t >= 0 && t <= 1)) throw InvalidArgument("a morph frame's t must be in [0, 1]");
  std::vector<Ball> balls;
  balls.reserve(p.pairs.size());
  for (const auto& [ia, ib] : p.pairs) {
    const TreeNode& na = p.a.nodes[std::size_t(ia)];
    const TreeNode& nb = p.b.nodes[std::size_t(ib)];
    // The ends exactly: no rounding of (1 - t) a + t b at t = 0 or 1.
    const Vec3 c = t == 0 ? na.position : t == 1 ? nb.position : Vec3((1 - t) * na.position + t * nb.position);
    const double r = t == 0 ? na.dt : t == 1 ? nb.dt : (1 - t) * na.dt + t * nb.dt;
    balls.push_back({c, r});
  }
  return regrow(p.a.grid, balls, {.metric = p.a.metric}, progress);
}

std::vector<std::array<int, 2>> read_correspondence(const std::filesystem::path& path) {
  using namespace json_util;
  const std::string src = path.string();
  const json j = parse_file(src);
  if (const json* fm = optional_field(j, "format"); fm && (!fm->is_string() || fm->get<std::string>() != "voxrig-correspondence"))
    bad(src, "format", "expected \"voxrig-correspondence\"");
  const json& pairs = field(j, "pairs", src, "");
  if (!pairs.is_array()) bad(src, "pairs", "expected an array of [node of A, node of B] pairs");
  std::vector<std::array<int, 2>> out;
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    const std::string where = "pairs[" + std::to_string(i) + "]";
    if (!pairs[i].is_array() || pairs[i].size() != 2) bad(src, where, "expected [node of A, node of B]");
    std::array<int, 2> p{};
    for (std::size_t k = 0; k < 2; ++k) {
      const long long v = integer(pairs[i][k], src, where);
      if (v < 0 || v > std::numeric_limits<int>::max()) bad(src, where, "node ids are integers >= 0");
      p[k] = int(v);
    }
    out.push_back(p);
  }
  return out;
}

}  // namespace voxrig
