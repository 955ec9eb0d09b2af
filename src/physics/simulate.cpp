#include "voxrig/physics/simulate.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <nlohmann/json.hpp>

#include "voxrig/core/error.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/regrow/reconstruct.hpp"

namespace voxrig {

void SimulateOptions::validate() const {
  if (frames < 1 || frames > 100000) throw InvalidArgument("--frames must be 1 .. 100000");
  if (!(std::isfinite(fps) && fps > 0 && fps <= 1000)) throw InvalidArgument("fps must be in (0, 1000]");
  if (!gravity.allFinite() || gravity.norm() > 1e9) throw InvalidArgument("--gravity must be three finite numbers (mm/s^2)");
  if (!(std::isfinite(stiffness) && stiffness >= 0 && stiffness <= 1e8))
    throw InvalidArgument("--stiffness must be a finite number in [0, 1e8] (1/s^2)");
  if (!(std::isfinite(damping) && damping >= 0 && damping <= 1e6))
    throw InvalidArgument("--damping must be a finite number in [0, 1e6] (1/s)");
  if (min_substeps < 1 || min_substeps > 10000) throw InvalidArgument("substeps must be 1 .. 10000");
  if (ground && !(std::isfinite(*ground) && std::abs(*ground) < 1e9)) throw InvalidArgument("--ground must be a finite height (mm)");
}

namespace {

constexpr int kSweeps = 24;  // Gauss-Seidel sweeps over the bones a substep

// A zero-length spring on a bone's vector: U = k/2 |(x_a - x_b) - (rest_a - rest_b)|^2, with
// equal and opposite forces on the two joints (conservative, momentum-free).
struct Spring {
  int a, b;         // the bone's tail and head joints
  Vec3 rest_offset;  // rest_a - rest_b (mm)
  double k;         // K x reduced mass (g/s^2)
};

// A collision ball of a bone: at (1 - t) head + t tail, radius r (mm).
struct BoneBall {
  int bone;       // the joint index whose bone carries it (its tail)
  int head;       // the bone's head joint
  double t, r;
};

std::vector<BoneBall> bone_balls(const SkeletonTree& tree, const Armature& arm, const std::vector<Vec3>& rest) {
  constexpr int kBins = 6;
  const double unit = tree.metric.unit_mm(tree.grid);
  std::vector<std::array<std::pair<double, double>, kBins>> best(arm.joints.size());  // (r, t) per bin
  for (auto& b : best) b.fill({-1, 0});
  for (std::size_t i = 0; i < tree.nodes.size(); ++i) {
    const int b = arm.node_bone[i];
    if (b <= 0 || arm.joints[std::size_t(b)].parent < 0) continue;
    const Vec3 h = rest[std::size_t(arm.joints[std::size_t(b)].parent)], tl = rest[std::size_t(b)];
    const Vec3 ax = tl - h;
    if (ax.squaredNorm() < 1e-12) continue;
    const double t = std::clamp((rest_world(tree, int(i)) - h).dot(ax) / ax.squaredNorm(), 0.0, 1.0);
    const int bin = std::min(kBins - 1, int(t * kBins));
    const double r = tree.nodes[i].dt * unit;
    if (r > best[std::size_t(b)][std::size_t(bin)].first) best[std::size_t(b)][std::size_t(bin)] = {r, t};
  }
  std::vector<BoneBall> out;
  for (std::size_t b = 0; b < best.size(); ++b)
    for (const auto& [r, t] : best[b])
      if (r > 0) out.push_back({int(b), arm.joints[b].parent, t, r});
  return out;
}

Eigen::Quaterniond smallest_rotation(const Vec3& from, const Vec3& to) {
  if (from.norm() == 0 || to.norm() == 0) return Eigen::Quaterniond::Identity();
  return Eigen::Quaterniond::FromTwoVectors(from, to).normalized();
}

}  // namespace

namespace {

// The joints' masses (g): the regrown volume, shared by ball volume among the bones (the bone
// ending at joint j owns the nodes bound to j), half of each bone to each of its two joints.
void assign_masses(Simulation& sim, const SkeletonTree& tree) {
  const std::size_t n = sim.armature.joints.size();
  const auto& J = sim.armature.joints;
  const Geometry& g = tree.grid;
  const double voxel_mm3 = g.spacing[0] * g.spacing[1] * g.spacing[2];
  const double total_g = double(count_nonzero(reconstruct(tree))) * voxel_mm3 * 1e-3;
  std::vector<double> ball(n, 0.0);
  double balls = 0;
  const double unit = tree.metric.unit_mm(g);
  for (std::size_t i = 0; i < tree.nodes.size(); ++i) {
    const double r = tree.nodes[i].dt * unit;
    const double v = r * r * r;
    const int b = sim.armature.node_bone[i];
    ball[std::size_t(std::max(b, 0))] += v;
    balls += v;
  }
  sim.mass.assign(n, 0.0);
  for (std::size_t j = 0; j < n; ++j) {
    const double m = balls > 0 ? total_g * ball[j] / balls : 0;
    if (J[j].parent < 0) {
      sim.mass[j] += m;
    } else {
      sim.mass[j] += m / 2;
      sim.mass[std::size_t(J[j].parent)] += m / 2;
    }
  }
  // A floor of a quarter of the mean: a joint that holds hardly any volume would otherwise be
  // thousands of times lighter than its neighbours, and the bone projection (inverse-mass
  // weighted) would barely move the heavy ends, leaving the bones stretched.
  const double floor_g = std::max(total_g / (4.0 * double(n)), 1e-9);
  for (double& m : sim.mass) m = std::max(m, floor_g);
}

// The pinned joints: the trunk (the root and every joint at least half as thick) unless pins are
// named.
void assign_pins(Simulation& sim, const SkeletonTree& tree, const SimulateOptions& opt) {
  const std::size_t n = sim.armature.joints.size();
  const auto& J = sim.armature.joints;
  sim.pinned.assign(n, false);
  if (opt.pins.empty()) {  // the trunk: the root and every joint at least half as thick
    const double r0 = tree.nodes[std::size_t(J[0].node)].dt;
    for (std::size_t j = 0; j < n; ++j) sim.pinned[j] = j == 0 || tree.nodes[std::size_t(J[j].node)].dt >= 0.5 * r0;
  }
  for (const std::string& p : opt.pins) {
    const int j = sim.armature.find(p);
    if (j < 0) throw InvalidArgument("--pin '" + p + "': no such joint (voxrig joints lists them)");
    sim.pinned[std::size_t(j)] = true;
  }
}

// One spring on every bone with a free end, of stiffness x the reduced mass.
std::vector<Spring> bone_springs(const Simulation& sim, const std::vector<Vec3>& rest, const SimulateOptions& opt) {
  const std::size_t n = sim.armature.joints.size();
  const auto& J = sim.armature.joints;
  std::vector<Spring> springs;
  for (std::size_t j = 0; j < n; ++j) {
    const int p = J[j].parent;
    if (p < 0 || (sim.pinned[j] && sim.pinned[std::size_t(p)])) continue;
    const double ma = sim.pinned[j] ? 0 : sim.mass[j], mb = sim.pinned[std::size_t(p)] ? 0 : sim.mass[std::size_t(p)];
    const double mu = ma == 0 ? mb : mb == 0 ? ma : ma * mb / (ma + mb);
    if (opt.stiffness * mu > 0) springs.push_back({int(j), p, rest[j] - rest[std::size_t(p)], opt.stiffness * mu});
  }
  return springs;
}

// What collides: the bones' balls, the pairs of balls apart at rest, and the ground's normal.
struct Contacts {
  std::vector<BoneBall> shapes;
  std::vector<std::pair<int, int>> pairs;
  Vec3 up;
};

Contacts contacts_of(Simulation& sim, const SkeletonTree& tree, const std::vector<Vec3>& rest, const SimulateOptions& opt) {
  const Geometry& g = tree.grid;
  Contacts k;
  auto& shapes = k.shapes;
  auto& pairs = k.pairs;
  k.up = opt.gravity.norm() > 0 ? Vec3(-opt.gravity.normalized()) : Vec3::UnitZ();
  const Vec3& up = k.up;
  if (sim.collisions) {
    shapes = bone_balls(tree, sim.armature, rest);
    auto at = [&](const BoneBall& b, const std::vector<Vec3>& p) {
      return Vec3((1 - b.t) * p[std::size_t(b.head)] + b.t * p[std::size_t(b.bone)]);
    };
    if (opt.ground) {
      sim.ground = *opt.ground;
    } else {
      double low = 1e300;
      const double unit = tree.metric.unit_mm(g);
      for (std::size_t i = 0; i < tree.nodes.size(); ++i)
        low = std::min(low, up.dot(rest_world(tree, int(i))) - tree.nodes[i].dt * unit);
      sim.ground = low;
    }
    for (std::size_t a = 0; a < shapes.size(); ++a)
      for (std::size_t b = a + 1; b < shapes.size(); ++b) {
        const BoneBall &A = shapes[a], &B = shapes[b];
        if (A.bone == B.bone || A.head == B.head || A.head == B.bone || B.head == A.bone) continue;
        if ((at(A, rest) - at(B, rest)).norm() < A.r + B.r) continue;  // touching at rest: one body
        pairs.push_back({int(a), int(b)});
      }
  }
  return k;
}

// The contacts (ground and limb against limb) and the cone limits applied to positions p.
void apply_contacts_and_limits(std::vector<Vec3>& p, const Contacts& k, Simulation& sim, const std::vector<double>& w,
                               const std::vector<Vec3>& rest) {
  const std::size_t n = sim.armature.joints.size();
  const auto& J = sim.armature.joints;
  const auto& shapes = k.shapes;
  const auto& pairs = k.pairs;
  const Vec3& up = k.up;
  // Each contact moves the two joints of a ball by inverse mass and its place along the bone.
  auto push = [&](std::vector<Vec3>& p, const std::array<std::pair<int, double>, 4>& g4, int count, const Vec3& dir,
                  double C) {
    double denom = 0;
    for (int q = 0; q < count; ++q) denom += w[std::size_t(g4[std::size_t(q)].first)] * g4[std::size_t(q)].second * g4[std::size_t(q)].second;
    if (denom <= 0) return;
    for (int q = 0; q < count; ++q) {
      const auto [j, gq] = g4[std::size_t(q)];
      p[std::size_t(j)] -= C * w[std::size_t(j)] * gq / denom * dir;
    }
    ++sim.contacts;
  };
  for (const BoneBall& b : shapes) {
    const Vec3 c = (1 - b.t) * p[std::size_t(b.head)] + b.t * p[std::size_t(b.bone)];
    const double C = up.dot(c) - b.r - sim.ground;
    if (C < 0) push(p, {{{b.head, 1 - b.t}, {b.bone, b.t}, {0, 0}, {0, 0}}}, 2, up, C);
  }
  for (const auto& [ia, ib] : pairs) {
    const BoneBall &A = shapes[std::size_t(ia)], &B = shapes[std::size_t(ib)];
    const Vec3 ca = (1 - A.t) * p[std::size_t(A.head)] + A.t * p[std::size_t(A.bone)];
    const Vec3 cb = (1 - B.t) * p[std::size_t(B.head)] + B.t * p[std::size_t(B.bone)];
    const Vec3 d = ca - cb;
    const double len = d.norm(), C = len - (A.r + B.r);
    if (C >= 0 || len < 1e-12) continue;
    push(p, {{{A.head, 1 - A.t}, {A.bone, A.t}, {B.head, -(1 - B.t)}, {B.bone, -B.t}}}, 4, Vec3(d / len), C);
  }
  // Cone limits, parents first, in the frame the parent bone has turned to.
  std::vector<Eigen::Quaterniond> world(n, Eigen::Quaterniond::Identity());
  for (std::size_t j = 1; j < n; ++j) {
    const int par = J[j].parent;
    if (par < 0) continue;
    const Eigen::Quaterniond& wp = world[std::size_t(par)];
    const Vec3 rest_dir = wp * (rest[j] - rest[std::size_t(par)]);
    Vec3 now = p[j] - p[std::size_t(par)];
    const double cone = J[j].limits.cone * 3.141592653589793 / 180;
    if (!sim.pinned[j] && J[j].limits.cone < 180 && now.norm() > 1e-12 && rest_dir.norm() > 1e-12) {
      const double ang = std::acos(std::clamp(now.normalized().dot(rest_dir.normalized()), -1.0, 1.0));
      if (ang > cone) {
        const Eigen::Quaterniond back = Eigen::Quaterniond::FromTwoVectors(now, rest_dir);
        now = Eigen::Quaterniond::Identity().slerp(1 - cone / ang, back) * now;
        p[j] = p[std::size_t(par)] + now;
      }
    }
    world[j] = (smallest_rotation(rest_dir, now) * wp).normalized();
  }
}

// Each bone's world rotation from its parent bone's, frame by frame, and the root's translation.
void bone_rotations(Simulation& sim, const std::vector<Vec3>& rest) {
  const std::size_t n = sim.armature.joints.size();
  const auto& J = sim.armature.joints;
  sim.local.assign(sim.position.size(), std::vector<Eigen::Quaterniond>(n, Eigen::Quaterniond::Identity()));
  for (std::size_t f = 0; f < sim.position.size(); ++f) {
    const auto& p = sim.position[f];
    std::vector<Eigen::Quaterniond> world(n, Eigen::Quaterniond::Identity());
    for (std::size_t j = 0; j < n; ++j) {  // parents before children
      const int par = J[j].parent;
      if (par < 0) continue;
      const Eigen::Quaterniond& wp = world[std::size_t(par)];
      const Vec3 rest_dir = wp * (rest[j] - rest[std::size_t(par)]);
      const Vec3 now_dir = p[j] - p[std::size_t(par)];
      world[j] = (smallest_rotation(rest_dir, now_dir) * wp).normalized();
      sim.local[f][j] = (wp.conjugate() * world[j]).normalized();
    }
    sim.root_translation.push_back(p[0] - rest[0]);
  }
}

}  // namespace

Simulation simulate(const SkeletonTree& tree, const SimulateOptions& opt, Progress& progress) {
  opt.validate();
  if (tree.nodes.empty()) throw InvalidData("the tree has no nodes");
  Simulation sim;
  sim.fps = opt.fps;
  sim.armature = build_armature(tree);
  const auto& J = sim.armature.joints;
  const std::size_t n = J.size();
  std::vector<Vec3> rest(n);
  for (std::size_t j = 0; j < n; ++j) rest[j] = rest_world(tree, J[j].node);

  assign_masses(sim, tree);
  assign_pins(sim, tree, opt);
  std::vector<double> w(n);  // inverse masses
  for (std::size_t j = 0; j < n; ++j) w[j] = sim.pinned[j] ? 0 : 1 / sim.mass[j];

  const std::vector<Spring> springs = bone_springs(sim, rest, opt);
  // Bones: joint, parent, rest length.
  std::vector<std::array<double, 3>> bones;
  for (std::size_t j = 0; j < n; ++j)
    if (J[j].parent >= 0) bones.push_back({double(j), double(J[j].parent), (rest[j] - rest[std::size_t(J[j].parent)]).norm()});

  double omega = std::sqrt(opt.stiffness);
  sim.substeps = std::max(opt.min_substeps, int(std::ceil(omega / (0.25 * opt.fps))));
  const double h = 1.0 / (opt.fps * sim.substeps);

  // Contacts and limits.
  sim.collisions = opt.collide && (tree.rig.has_value() || opt.ground.has_value());
  const Contacts contacts = sim.collisions ? contacts_of(sim, tree, rest, opt) : Contacts{};
  std::vector<Vec3> x = rest, prev = rest, acc(n);
  // Energy at a state `now`, with central velocities (after - before) / 2h.
  auto energy = [&](const std::vector<Vec3>& now, const std::vector<Vec3>& before, const std::vector<Vec3>& after) {
    double e = 0;
    for (std::size_t j = 0; j < n; ++j) {
      if (sim.pinned[j]) continue;
      const Vec3 v = (after[j] - before[j]) / (2 * h);
      e += 0.5 * sim.mass[j] * v.squaredNorm() - sim.mass[j] * opt.gravity.dot(now[j] - rest[j]);
    }
    for (const Spring& s : springs)
      e += 0.5 * s.k * (now[std::size_t(s.a)] - now[std::size_t(s.b)] - s.rest_offset).squaredNorm();
    return e;
  };
  sim.position.push_back(x);
  sim.energy.push_back(energy(x, x, x));
  for (int f = 1; f < opt.frames; ++f) {
    progress.check();
    for (int s = 0; s < sim.substeps; ++s) {
      for (std::size_t j = 0; j < n; ++j) acc[j] = sim.pinned[j] ? Vec3::Zero() : opt.gravity;
      for (const Spring& sp : springs) {
        const std::size_t a = std::size_t(sp.a), b = std::size_t(sp.b);
        const Vec3 f = -sp.k * (x[a] - x[b] - sp.rest_offset);
        acc[a] += w[a] * f;
        acc[b] -= w[b] * f;
      }
      std::vector<Vec3> next(n);
      for (std::size_t j = 0; j < n; ++j)
        next[j] = sim.pinned[j] ? x[j] : Vec3(x[j] + (1 - opt.damping * h) * (x[j] - prev[j]) + acc[j] * h * h);
      for (int sweep = 0; sweep < kSweeps; ++sweep)
        for (const auto& b : bones) {
          const std::size_t c = std::size_t(b[0]), p = std::size_t(b[1]);
          const double wc = w[c], wp = w[p];
          if (wc + wp == 0) continue;
          const Vec3 d = next[c] - next[p];
          const double len = d.norm();
          if (len == 0) continue;
          const Vec3 corr = (len - b[2]) / (len * (wc + wp)) * d;
          next[c] -= wc * corr;
          next[p] += wp * corr;
        }
      if (sim.collisions) apply_contacts_and_limits(next, contacts, sim, w, rest);
      if (s + 1 == sim.substeps) sim.energy.push_back(energy(x, prev, next));
      prev = x;
      x = next;
    }
    sim.position.push_back(x);
    progress.update("simulate", double(f + 1) / opt.frames);
  }

  bone_rotations(sim, rest);
  return sim;
}

nlohmann::json animation_to_json(const Simulation& sim) {
  const auto& J = sim.armature.joints;
  nlohmann::json keys = nlohmann::json::array();
  for (std::size_t f = 0; f < sim.local.size(); ++f) {
    nlohmann::json rot = nlohmann::json::array();
    for (std::size_t j = 0; j < J.size(); ++j) {
      if (J[j].parent < 0) continue;
      const Eigen::Quaterniond& q = sim.local[f][j];
      if (q.angularDistance(Eigen::Quaterniond::Identity()) < 1e-12) continue;
      rot.push_back({{"joint", J[std::size_t(J[j].parent)].name},
                     {"child", J[j].name},
                     {"quaternion", {q.w(), q.x(), q.y(), q.z()}}});
    }
    nlohmann::json pose = {{"rotations", rot}};
    const Vec3& t = sim.root_translation[f];
    if (t.norm() > 0) pose["root_translation"] = {t.x(), t.y(), t.z()};
    keys.push_back({{"time", double(f) / sim.fps}, {"pose", pose}});
  }
  return {{"format", "voxrig-animation"}, {"version", 1}, {"fps", sim.fps}, {"interpolation", "linear"}, {"keyframes", keys}};
}

}  // namespace voxrig
