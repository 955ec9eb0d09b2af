// Centrelines: analytic tubes (straight, helix, Y), frames, clearance, errors, and the network.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <numbers>

#include "path_fixtures.hpp"
#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/dt/euclidean.hpp"
#include "voxrig/path/centerline.hpp"
#include "voxrig/path/network.hpp"
#include "voxrig/skeleton/thinness.hpp"

using namespace voxrig;

using fixtures::tree_of;
using fixtures::tube;

namespace {

void expect_frames_orthonormal(const Centerline& c) {
  for (const PathSample& s : c.samples) {
    ASSERT_NEAR(s.forward.norm(), 1.0, 1e-9);
    ASSERT_NEAR(s.up.norm(), 1.0, 1e-9);
    ASSERT_NEAR(s.forward.dot(s.up), 0.0, 1e-9);
  }
}

void expect_inside(const Mask& m, const Centerline& c) {
  for (const PathSample& s : c.samples) {
    const int i = int(std::lround(s.index.x())), j = int(std::lround(s.index.y())), k = int(std::lround(s.index.z()));
    ASSERT_TRUE(m.contains(i, j, k) && m(i, j, k)) << "sample at s = " << s.s_mm << " mm lies outside the object";
  }
}

std::vector<Vec3> helix_points(double R, double pitch, double turns, const Vec3& c, int n = 400) {
  std::vector<Vec3> p;
  for (int i = 0; i <= n; ++i) {
    const double a = 2 * std::numbers::pi * turns * i / n;
    p.push_back(c + Vec3(R * std::cos(a), R * std::sin(a), pitch * turns * i / n));
  }
  return p;
}

}  // namespace

TEST(Centerline, StraightTubeLengthRadiusAndFrames) {
  const double R = 6;
  const Mask m = tube(fixtures::dims(80, 20, 20), {Vec3(10, 10, 10), Vec3(70, 10, 10)}, R);
  const SkeletonTree t = tree_of(m);
  const BallSet balls(t);
  const int a = node_at(t, balls, Vec3(15, 10, 10)), b = node_at(t, balls, Vec3(65, 10, 10));
  const Centerline c = path_between(t, a, b);
  const Vec3 pa = t.nodes[std::size_t(a)].position, pb = t.nodes[std::size_t(b)].position;
  // Endpoints on their nodes; arc length = the straight distance to 1 %.
  EXPECT_LE((c.samples.front().index - pa).norm(), 1.0);
  EXPECT_LE((c.samples.back().index - pb).norm(), 1.0);
  EXPECT_NEAR(c.length_mm, (pb - pa).norm(), 0.01 * (pb - pa).norm());
  EXPECT_LT(c.tortuosity(), 0.01);
  for (const PathSample& s : c.samples) EXPECT_NEAR(s.radius_mm, R, 1.0) << "at s = " << s.s_mm;
  // Samples every 0.5 mm, arc lengths increasing.
  for (std::size_t i = 1; i + 1 < c.samples.size(); ++i) EXPECT_NEAR(c.samples[i].s_mm - c.samples[i - 1].s_mm, 0.5, 1e-9);
  expect_frames_orthonormal(c);
  expect_inside(m, c);
  // A straight line needs no turn of the up vector at all.
  EXPECT_LT(c.max_turn_deg, 0.5);
}

TEST(Centerline, HelixFramesDoNotTwistWhereFrenetWouldFlip) {
  // A helix tube: curvature everywhere, torsion constant. The rotation-minimising frame turns
  // about the tangent by the torsion only (a small, steady amount per sample); a Frenet normal
  // points at the axis and would turn by the whole curvature direction.
  const auto pts = helix_points(14, 20, 1.5, Vec3(24, 24, 6));
  const Mask m = tube(fixtures::dims(48, 48, 44), pts, 4.5);
  const SkeletonTree t = tree_of(m, 1.5);
  const BallSet balls(t);
  const int a = node_at(t, balls, pts[20]), b = node_at(t, balls, pts[380]);
  PathOptions opt;
  opt.step = 0.5;
  const Centerline c = path_between(t, a, b, opt);
  ASSERT_GT(c.samples.size(), 100u);
  expect_frames_orthonormal(c);
  expect_inside(m, c);
  // Exact helix: torsion tau = pitch / (2 pi) / (R^2 + (pitch / 2 pi)^2) = 0.0155 / mm, so the
  // RMF's up turns by ~0.45 degree per 0.5 mm relative to the Frenet frame; allow a skeleton's
  // wobble on top.
  EXPECT_LT(c.max_turn_deg, 5.0);
  // The Frenet normal of the same samples turns far more somewhere (it is not defined by the
  // path's neighbourhood alone and jumps where the discrete curvature direction does).
  double frenet_max = 0;
  Vec3 prev = Vec3::Zero();
  for (std::size_t i = 1; i + 1 < c.samples.size(); ++i) {
    Vec3 n = c.samples[i + 1].forward - c.samples[i - 1].forward;
    n -= n.dot(c.samples[i].forward) * c.samples[i].forward;
    if (n.norm() < 1e-12) continue;
    n.normalize();
    if (prev != Vec3::Zero()) frenet_max = std::max(frenet_max, std::acos(std::clamp(n.dot(prev), -1.0, 1.0)) * 180 / M_PI);
    prev = n;
  }
  EXPECT_GT(frenet_max, c.max_turn_deg);
  // Radii: the tube's radius within one voxel.
  for (const PathSample& s : c.samples) EXPECT_NEAR(s.radius_mm, 4.5, 1.0);
}

TEST(Centerline, RotationMinimisingUpOnACircleStaysNormalToItsPlane) {
  std::vector<Vec3> x, tg;
  for (int i = 0; i <= 200; ++i) {
    const double a = 2 * std::numbers::pi * i / 200;
    x.emplace_back(10 * std::cos(a), 10 * std::sin(a), 0);
    tg.emplace_back(-std::sin(a), std::cos(a), 0);
  }
  const auto up = rotation_minimising_up(x, tg, Vec3(0, 0, 1));
  for (const Vec3& u : up) EXPECT_NEAR(u.z(), 1.0, 1e-9);  // a planar curve: no twist at all
  const auto up2 = rotation_minimising_up(x, tg, Vec3(std::cos(0.0), 0, 0) + Vec3(0, 0, 0));
  // Starting in the plane (pointing at the centre's opposite), up follows the radial direction.
  for (std::size_t i = 0; i < x.size(); ++i) EXPECT_NEAR(up2[i].dot(x[i] / 10), 1.0, 1e-6);
}

TEST(Centerline, DefaultEndsAreTheLongestPath) {
  // An L: the longest path runs from one arm's end to the other's.
  const Mask m = tube(fixtures::dims(60, 60, 16), {Vec3(8, 8, 8), Vec3(50, 8, 8), Vec3(50, 50, 8)}, 4);
  const SkeletonTree t = tree_of(m);
  const auto e = longest_path_ends(t);
  const Vec3 a = t.nodes[std::size_t(e[0])].position, b = t.nodes[std::size_t(e[1])].position;
  const double d1 = std::min((a - Vec3(8, 8, 8)).norm(), (a - Vec3(50, 50, 8)).norm());
  const double d2 = std::min((b - Vec3(8, 8, 8)).norm(), (b - Vec3(50, 50, 8)).norm());
  EXPECT_LT(d1, 6.0);
  EXPECT_LT(d2, 6.0);
  EXPECT_GT((a - b).norm(), 40.0);
  const Centerline c = path_between(t, e[0], e[1]);
  expect_inside(m, c);
  EXPECT_GT(c.length_mm, 70.0);
}

TEST(Centerline, ClearanceHoldsOnABentTube) {
  // A sharp zig-zag: smoothing would cut the corners; clearance keeps the samples off the wall.
  const Mask m = tube(fixtures::dims(70, 40, 14), {Vec3(6, 7, 7), Vec3(34, 32, 7), Vec3(62, 7, 7)}, 3.5);
  const SkeletonTree t = tree_of(m);
  const BallSet balls(t);
  PathOptions opt;
  opt.smoothing = 4;  // as strong as allowed
  const Centerline c = path_between(t, node_at(t, balls, Vec3(8, 9, 7)), node_at(t, balls, Vec3(60, 9, 7)), opt);
  expect_inside(m, c);
  // The true distance to the wall (the mask's EDT at the sample's voxel, less the half voxel
  // the rounding may add) is at least half the local radius less a voxel.
  const Grid<float> edt = euclidean_distance(m);
  for (const PathSample& s : c.samples) {
    const int i = int(std::lround(s.index.x())), j = int(std::lround(s.index.y())), k = int(std::lround(s.index.z()));
    EXPECT_GE(edt(i, j, k), 0.5 * s.radius_mm - 1.0) << "at s = " << s.s_mm;
  }
  // Where the balls cover the path (dense skeletons), they certify the clearance themselves.
  const Mask straight = tube(fixtures::dims(60, 20, 20), {Vec3(8, 10, 10), Vec3(52, 10, 10)}, 6);
  const SkeletonTree ts = tree_of(straight);
  const BallSet bs(ts);
  const Centerline cs = path_between(ts, node_at(ts, bs, Vec3(12, 10, 10)), node_at(ts, bs, Vec3(48, 10, 10)), opt);
  EXPECT_EQ(cs.outside_balls, 0u);
  for (const PathSample& s : cs.samples) EXPECT_GE(bs.clearance(s.world), 0.5 * s.radius_mm - 0.15) << "at s = " << s.s_mm;
}

TEST(Centerline, BadRequestsAreRefused) {
  const Mask m = tube(fixtures::dims(40, 16, 16), {Vec3(6, 8, 8), Vec3(34, 8, 8)}, 4);
  const SkeletonTree t = tree_of(m);
  const BallSet balls(t);
  EXPECT_THROW(node_at(t, balls, Vec3(100, 8, 8)), InvalidArgument);
  try {
    node_at(t, balls, Vec3(20, 1, 8));
    FAIL() << "a background point was accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("nearest object voxel"), std::string::npos) << e.what();
  }
  const int a = node_at(t, balls, Vec3(20, 8, 8));
  EXPECT_THROW(path_between(t, a, a), InvalidArgument);
  PathOptions bad;
  bad.step = 0;
  EXPECT_THROW(bad.validate(), InvalidArgument);
  bad.step = -1;
  EXPECT_THROW(path_between(t, 0, 1, bad), InvalidArgument);
}

TEST(Centerline, NearestObjectVoxelIsInsideAndNear) {
  const Mask m = tube(fixtures::dims(40, 16, 16), {Vec3(6, 8, 8), Vec3(34, 8, 8)}, 4);
  const SkeletonTree t = tree_of(m);
  const BallSet balls(t);
  const Index3 v = balls.nearest_inside_voxel(Vec3(20, 1, 8));
  EXPECT_TRUE(m(v[0], v[1], v[2]));
  EXPECT_LE(std::abs(v[1] - 4), 2) << "the object's edge is at y = 4";
}

TEST(Centerline, ForestPointsInDifferentComponentsAreRefused) {
  Mask m = tube(fixtures::dims(50, 16, 16), {Vec3(5, 8, 8), Vec3(18, 8, 8)}, 3);
  const Mask m2 = tube(fixtures::dims(50, 16, 16), {Vec3(30, 8, 8), Vec3(44, 8, 8)}, 3);
  for (std::size_t i = 0; i < m.size(); ++i) m.values()[i] |= m2.values()[i];
  const SkeletonTree t = build_skeleton_tree(extract_skeleton(m, {.thinness = 2.0}), {.alpha = 0.9, .cull_distance = 3.0});
  ASSERT_EQ(t.components(), 2u);
  const BallSet balls(t);
  const int a = node_at(t, balls, Vec3(10, 8, 8)), b = node_at(t, balls, Vec3(38, 8, 8));
  try {
    path_between(t, a, b);
    FAIL() << "a path across components";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("different components"), std::string::npos) << e.what();
  }
}

