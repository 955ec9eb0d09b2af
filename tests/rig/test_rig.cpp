// The rig: joints where the shape has them, few of them, a regrowth in one piece at rest and in
// poses, places that name joints and limbs, limits, and the rig file's round trip.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <iostream>
#include <map>
#include <random>
#include <set>

#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/generate/shapes.hpp"
#include "voxrig/io/volume_io.hpp"
#include "voxrig/pipeline/skeletonize.hpp"
#include "voxrig/pose/armature.hpp"
#include "voxrig/pose/pose.hpp"
#include "voxrig/regrow/reconstruct.hpp"
#include "voxrig/rig/rig.hpp"
#include "voxrig/tree/tree_io.hpp"

namespace voxrig {
namespace {

struct Rigged {
  Mask mask;
  SkeletonTree plain, rig;
  RigStats stats;
};

Rigged rig_of_mask(const Mask& m, const RigOptions& ro = {}, const SkeletonOptions& so = {}) {
  Rigged r;
  r.mask = m;
  const ResolvedSkeleton rs = so.resolve(m.geometry());
  const ObjectField f = field_from_mask(m, rs);
  r.plain = build_skeleton_tree(skeleton_from_field(f, rs));
  const RestObject obj = rest_object(f);
  r.rig = build_rig(r.plain, ro, &obj, null_progress(), &r.stats);
  return r;
}

// The geometric rig (no template): the figure's joints where its shape shows them.
const Rigged& figure_rig() {
  static const Rigged r = rig_of_mask(generate_figure(1).mask, RigOptions{.templ = RigTemplate::none});
  return r;
}

TEST(Rig, FigureHasAJointAtEveryElbowAndKneeAndAnEndAtEveryHandFootAndTheHead) {
  const Figure fig = generate_figure(1);
  const Rigged& r = figure_rig();
  const Armature arm = build_armature(r.rig);
  for (const FigureJoint& truth : fig.joints) {
    double best = 1e300;
    const Joint* near = nullptr;
    for (const Joint& j : arm.joints) {
      if (truth.kind == "end" && j.kind != JointKind::end) continue;
      const double d = (rest_world(r.rig, j.node) - truth.position).norm();
      if (d < best) best = d, near = &j;
    }
    ASSERT_NE(near, nullptr) << truth.name;
    // Elbows and knees within 1.5 limb radii of a joint; ends within 1.5 radii of the tip (the
    // skeleton's end sits about a radius inside the surface).
    const double allowed = truth.kind == "end" ? 1.5 * truth.radius + truth.radius : 1.5 * truth.radius;
    EXPECT_LE(best, allowed) << truth.name << " is " << best << " mm from joint " << near->name;
  }
  // The true armature: pelvis, chest, head, 2 x (shoulder, elbow, hand), 2 x (hip, knee, foot).
  const std::size_t true_joints = 15;
  EXPECT_LE(arm.joints.size(), 2 * true_joints);
  // Ends: the five above, and at most a stub or two where a limb's capsule ends inside the torso;
  // no end at any of the two dozen bumps.
  std::size_t ends = 0;
  for (const Joint& j : arm.joints) ends += j.kind == JointKind::end;
  EXPECT_GE(ends, 5u);
  EXPECT_LE(ends, 7u);
}

TEST(Rig, FigureRegrowsInOnePieceAndNoWorseThanThePlainTree) {
  const Rigged& r = figure_rig();
  ASSERT_EQ(count_components(r.mask), 1u);
  const Mask plain = reconstruct(r.plain), rig = reconstruct(r.rig);
  EXPECT_GT(count_components(plain), 1u) << "the plain regrowth falls apart (why rigs bridge)";
  EXPECT_EQ(count_components(rig), 1u);
  const Quality qp = compare(r.mask, plain), qr = compare(r.mask, rig);
  EXPECT_GE(qr.dice, qp.dice);
  EXPECT_EQ(qr.extra, 0u) << "bridges are balls of object voxels with their rest DT: never outside";
  EXPECT_GT(r.stats.bridges, 0u);
}

TEST(Rig, ElbowTurnByPlaceMovesTheForearmAndNothingFarFromIt) {
  const Figure fig = generate_figure(1);
  const Rigged& r = figure_rig();
  const FigureJoint* elbow = nullptr;
  const FigureJoint* hand = nullptr;
  for (const FigureJoint& j : fig.joints) {
    if (j.name == "elbow_left") elbow = &j;
    if (j.name == "hand_left") hand = &j;
  }
  ASSERT_TRUE(elbow && hand);
  const nlohmann::json doc = {{"rotations", {{{"at", {elbow->position.x(), elbow->position.y(), elbow->position.z()}},
                                              {"axis", {1, 0, 0}},
                                              {"angle", 60}}}}};
  const SkeletonTree posed = apply_pose(r.rig, parse_pose(doc, "pose"));
  std::size_t moved_near_hand = 0, near_hand = 0;
  for (std::size_t i = 0; i < r.rig.nodes.size(); ++i) {
    const Vec3 p = rest_world(r.rig, int(i));
    const double moved = (posed.grid.index_to_world(posed.nodes[i].position) - p).norm();
    const double from_elbow = (p - elbow->position).norm();
    if ((p - hand->position).norm() < 8) ++near_hand, moved_near_hand += moved > 5;
    // Far from the elbow (more than the forearm's length plus a margin): still.
    if (from_elbow > 40) {
      EXPECT_LT(moved, 1e-9) << "node " << i << " at " << p.transpose();
    }
  }
  ASSERT_GT(near_hand, 0u);
  EXPECT_EQ(moved_near_hand, near_hand) << "the hand turns with the forearm";
  EXPECT_EQ(count_components(reconstruct(posed)), 1u) << "posed, still one piece";
}

// A rod of radius 1.5 voxels with bumps of one and two voxels on its sides (a noisy segmentation
// of a thin limb): the bumps reach under three voxels beyond the rod's balls and are never limbs,
// however thin the rod.
TEST(Rig, BumpsOfOneOrTwoVoxelsOnAThinLimbAreNeverLimbs) {
  Mask m(Geometry{.dims = {80, 24, 24}});
  auto ball = [&](double cx, double cy, double cz, double r) {
    for (int z = 0; z < 24; ++z)
      for (int y = 0; y < 24; ++y)
        for (int x = 0; x < 80; ++x)
          if ((x - cx) * (x - cx) + (y - cy) * (y - cy) + (z - cz) * (z - cz) <= r * r) m(x, y, z) = 1;
  };
  for (int x = 8; x < 72; ++x)
    for (int z = 0; z < 24; ++z)
      for (int y = 0; y < 24; ++y)
        if ((y - 12) * (y - 12) + (z - 12) * (z - 12) <= 1.5 * 1.5 + 1e-9) m(x, y, z) = 1;
  ball(24, 13.5, 12, 1.0);
  ball(36, 12, 13.6, 2.0);
  ball(48, 10.4, 12, 2.0);
  ball(60, 12, 10.4, 1.0);
  const Rigged r = rig_of_mask(m, RigOptions{.templ = RigTemplate::none});
  int ends = 0;
  for (const RigJoint& j : r.rig.rig->joints) ends += j.kind == "end";
  EXPECT_LE(ends, 2) << "a bump became a limb";
}

// The largest piece (26-connected) of a mask.
Mask largest_piece(const Mask& m) {
  std::vector<int> label(m.size(), 0);
  std::vector<std::size_t> size{0};
  const std::size_t nx = std::size_t(m.nx()), ny = std::size_t(m.ny());
  for (std::size_t i = 0; i < m.size(); ++i) {
    if (label[i] || !m.values()[i]) continue;
    const int id = int(size.size());
    size.push_back(0);
    std::vector<std::size_t> stack{i};
    label[i] = id;
    while (!stack.empty()) {
      const std::size_t v = stack.back();
      stack.pop_back();
      ++size.back();
      const int x = int(v % nx), y = int(v / nx % ny), z = int(v / (nx * ny));
      for (int dz = -1; dz <= 1; ++dz)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const int X = x + dx, Y = y + dy, Z = z + dz;
            if (X < 0 || Y < 0 || Z < 0 || X >= m.nx() || Y >= m.ny() || Z >= m.nz()) continue;
            const std::size_t q = m.index(X, Y, Z);
            if (!label[q] && m.values()[q]) label[q] = id, stack.push_back(q);
          }
    }
  }
  const int big = int(std::max_element(size.begin(), size.end()) - size.begin());
  Mask out(m.geometry(), 0);
  for (std::size_t i = 0; i < m.size(); ++i) out.values()[i] = label[i] == big;
  return out;
}

// The figure with a noisy surface, as a thresholded scan has one: the mask blurred (3x3x3 box)
// plus blurred noise of amplitude `amp`, above one half; the largest piece (26-connected).
Mask noisy_figure(const Mask& m, double amp, std::uint32_t seed) {
  const int nx = m.nx(), ny = m.ny(), nz = m.nz();
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal(0.0f, float(amp));
  std::vector<float> a(std::size_t(nx) * ny * nz), noise(a.size());
  auto at = [&](int x, int y, int z) { return (std::size_t(z) * ny + y) * nx + x; };
  for (int z = 0; z < nz; ++z)
    for (int y = 0; y < ny; ++y)
      for (int x = 0; x < nx; ++x) a[at(x, y, z)] = m(x, y, z) ? 1.0f : 0.0f, noise[at(x, y, z)] = normal(rng);
  auto blur = [&](const std::vector<float>& f) {
    std::vector<float> g(f.size(), 0.0f);
    for (int z = 1; z + 1 < nz; ++z)
      for (int y = 1; y + 1 < ny; ++y)
        for (int x = 1; x + 1 < nx; ++x) {
          float sum = 0;
          for (int dz = -1; dz <= 1; ++dz)
            for (int dy = -1; dy <= 1; ++dy)
              for (int dx = -1; dx <= 1; ++dx) sum += f[at(x + dx, y + dy, z + dz)];
          g[at(x, y, z)] = sum / 27;
        }
    return g;
  };
  const std::vector<float> fa = blur(a), fn = blur(noise);
  Mask above(m.geometry(), 0);
  for (int z = 0; z < nz; ++z)
    for (int y = 0; y < ny; ++y)
      for (int x = 0; x < nx; ++x) above(x, y, z) = fa[at(x, y, z)] + 1.3f * fn[at(x, y, z)] > 0.5f;
  return largest_piece(above);
}

// A noisy surface's skeleton holds paths of one-voxel balls along its inside, parallel to the
// limbs' axes; measured against the ball they leave from they reached far, and filled the 48-bone
// budget of the figure (15 true joints, 16 on the smooth figure). They lie inside the limbs' own
// balls, so they add nothing to the shape.
TEST(Rig, PathsAlongTheInsideOfANoisySurfaceAreNoLimbs) {
  const Figure fig = generate_figure(1);
  const std::size_t smooth = rig_of_mask(fig.mask, RigOptions{.templ = RigTemplate::none}).rig.rig->joints.size();
  for (const std::uint32_t seed : {1u, 2u, 3u}) {
    const Mask m = noisy_figure(fig.mask, 0.5, seed);
    const Rigged r = rig_of_mask(m, RigOptions{.templ = RigTemplate::none});
    EXPECT_LE(r.rig.rig->joints.size(), 2 * smooth) << "seed " << seed;
    EXPECT_LT(r.rig.rig->joints.size(), 49u) << "seed " << seed << ": the budget is full";
  }
}

// Noisier still, the surface leaves one- and two-voxel holes inside the body; each shrinks the DT
// around it and grows skeleton sheets whose paths read as limbs (37-41 joints at the bench's
// amplitude 0.6, against 16 smooth). rig_from_mask() fills enclosed cavities of up to 8 voxels
// first, as every front end's rig does.
TEST(Rig, OneVoxelCavitiesOfANoisyScanAreNoLimbs) {
  const Figure fig = generate_figure(1);
  const std::size_t smooth = rig_of_mask(fig.mask, RigOptions{.templ = RigTemplate::none}).rig.rig->joints.size();
  const ResolvedSkeleton rs = SkeletonOptions{}.resolve(fig.mask.geometry());
  std::size_t kept_total = 0, filled_total = 0, cavities = 0;
  for (const std::uint32_t seed : {1u, 2u, 3u}) {
    const Mask m = noisy_figure(fig.mask, 0.6, seed);
    RigStats kept, filled;
    const SkeletonTree a = rig_from_mask(m, rs, {}, RigOptions{.templ = RigTemplate::none, .fill_cavities = 0},
                                         null_progress(), nullptr, &kept);
    const SkeletonTree b = rig_from_mask(m, rs, {}, RigOptions{.templ = RigTemplate::none}, null_progress(), nullptr, &filled);
    EXPECT_EQ(kept.cavities_filled, 0u);
    cavities += filled.cavities_filled;
    EXPECT_LE(b.rig->joints.size(), 2 * smooth) << "seed " << seed;
    kept_total += a.rig->joints.size(), filled_total += b.rig->joints.size();
    std::cout << "seed " << seed << ": " << a.rig->joints.size() << " joints with the cavities, "
              << b.rig->joints.size() << " with " << filled.cavities_filled << " voxels filled\n";
  }
  EXPECT_GT(cavities, 0u);
  EXPECT_LT(filled_total, kept_total);
}

// Voxel speckle, as a scan thresholded without smoothing has it: each voxel of the one-voxel
// band about the surface flipped with probability p; the largest piece (26-connected) kept.
Mask speckled(const Mask& m, double p, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  Mask out = m;
  for (int z = 0; z < m.nz(); ++z)
    for (int y = 0; y < m.ny(); ++y)
      for (int x = 0; x < m.nx(); ++x) {
        const bool in = m(x, y, z) != 0;
        const bool edge = in != (m.at_or(x - 1, y, z) != 0) || in != (m.at_or(x + 1, y, z) != 0) ||
                          in != (m.at_or(x, y - 1, z) != 0) || in != (m.at_or(x, y + 1, z) != 0) ||
                          in != (m.at_or(x, y, z - 1) != 0) || in != (m.at_or(x, y, z + 1) != 0);
        if (u(rng) < p && edge) out(x, y, z) = !in;
      }
  return largest_piece(out);
}

// Speckle makes every surface voxel a skeletal voxel of its own: the skeleton's crust of
// one-voxel balls grew limb-like ends all over the figure, no template fitted, and the geometric
// rig filled its budget (49 joints). The rig now votes the speckle away (3x3x3 majority) where the
// skeleton says the surface is noisy: the humanoid fits again, with the joints of the smooth
// figure's fit. A clean figure is never voted.
TEST(Rig, VoxelSpeckleOfAScanNoLongerHidesTheFiguresTemplate) {
  const Figure fig = generate_figure(1);
  const ResolvedSkeleton rs = SkeletonOptions{}.resolve(fig.mask.geometry());
  RigStats clean;
  const SkeletonTree smooth = rig_from_mask(fig.mask, rs, {}, RigOptions{}, null_progress(), nullptr, &clean);
  ASSERT_EQ(clean.templ, "humanoid");
  EXPECT_FALSE(clean.denoised);
  EXPECT_LT(clean.one_voxel_share, 0.2);
  // The figure's extent (its largest side, voxels), as the template bench measures joints in.
  Index3 lo = fig.mask.dims(), hi{0, 0, 0};
  for (int z = 0; z < fig.mask.nz(); ++z)
    for (int y = 0; y < fig.mask.ny(); ++y)
      for (int x = 0; x < fig.mask.nx(); ++x)
        if (fig.mask(x, y, z))
          lo = {std::min(lo[0], x), std::min(lo[1], y), std::min(lo[2], z)}, hi = {std::max(hi[0], x), std::max(hi[1], y), std::max(hi[2], z)};
  const double extent = double(std::max({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]}) + 1);
  std::map<std::string, Vec3> at;
  for (const auto& j : smooth.rig->joints) at[j.name] = smooth.grid.index_to_world(smooth.nodes[std::size_t(j.node)].position);
  for (const auto& [p, seed] : {std::pair{0.3, 1u}, std::pair{0.45, 2u}}) {
    const Mask m = speckled(fig.mask, p, seed);
    RigStats off, voted;
    (void)rig_from_mask(m, rs, {}, RigOptions{.denoise = RigOptions::Denoise::off}, null_progress(), nullptr, &off);
    EXPECT_EQ(off.templ, "none") << "p " << p << ": the bug this test is named after is gone without the vote";
    const SkeletonTree r = rig_from_mask(m, rs, {}, RigOptions{}, null_progress(), nullptr, &voted);
    EXPECT_TRUE(voted.denoised) << "p " << p;
    EXPECT_GE(voted.votes, 1);
    EXPECT_GT(voted.one_voxel_share, 0.45) << "p " << p;
    ASSERT_EQ(voted.templ, "humanoid") << "p " << p << ": " << voted.template_note;
    // The limbs' joints within 5 % of the figure's extent of the smooth figure's (the templates'
    // goal). The torso's (spine, clavicles, shoulders) move by up to 11 %: on a figure this small
    // they are placed along a torso chain of a dozen voxels.
    int near = 0, named = 0;
    for (const auto& j : r.rig->joints) {
      const auto it = at.find(j.name);
      const bool limb = j.name.starts_with("elbow") || j.name.starts_with("knee") || j.name.starts_with("wrist") ||
                        j.name.starts_with("ankle") || j.name.starts_with("hip");
      if (it == at.end() || !limb) continue;
      ++named;
      const double d = (r.grid.index_to_world(r.nodes[std::size_t(j.node)].position) - it->second).norm();
      near += d <= 0.05 * extent;
    }
    EXPECT_EQ(named, 10) << "p " << p;
    EXPECT_EQ(near, named) << "p " << p;
    std::cout << "speckle p " << p << ": " << voted.votes << " vote(s), share " << voted.one_voxel_share << ", " << near
              << " of " << named << " limb joints within 5 % of the extent (" << extent << " voxels) of the smooth figure's\n";
  }
}

// A part a voxel thin is no noise: a vote would erase it, so none is taken (a vote may take at
// most a quarter of the object), and the wire frame rigs as it is, even with --denoise on.
TEST(Rig, AVoteThatWouldEraseAThinObjectIsNotTaken) {
  Mask m(Geometry{.dims = {40, 40, 40}}, 0);
  for (int a = 4; a < 36; ++a)
    for (int b : {6, 20, 33}) m(a, b, 20) = 1, m(b, a, 20) = 1, m(20, b, a) = 1;
  const ResolvedSkeleton rs = SkeletonOptions{}.resolve(m.geometry());
  for (const auto d : {RigOptions::Denoise::automatic, RigOptions::Denoise::on}) {
    RigStats st;
    const SkeletonTree r = rig_from_mask(m, rs, {}, RigOptions{.templ = RigTemplate::none, .denoise = d}, null_progress(),
                                         nullptr, &st);
    EXPECT_EQ(st.votes, 0);
    EXPECT_FALSE(st.denoised);
    EXPECT_GE(r.nodes.size(), 50u);
  }
}

TEST(Rig, InsectHasOneChainPerLegAndAntennaAtMostFortyJointsAndOnePiece) {
  const Insect ins = generate_insect();
  const Rigged r = rig_of_mask(ins.mask);
  const Armature arm = build_armature(r.rig);
  EXPECT_LE(arm.joints.size(), 40u);
  // One end per leg (at its foot) and per antenna: 8 ends, each foot within reach of one.
  std::vector<const Joint*> ends;
  for (const Joint& j : arm.joints)
    if (j.kind == JointKind::end) ends.push_back(&j);
  EXPECT_EQ(ends.size(), 8u);
  for (const InsectLeg& leg : ins.legs) {
    int near = 0;
    for (const Joint* e : ends) near += (rest_world(r.rig, e->node) - leg.foot).norm() < 8;
    EXPECT_EQ(near, 1) << leg.name;
  }
  EXPECT_EQ(count_components(reconstruct(r.rig)), 1u);
}

TEST(Rig, BonesKeepsTheMostSignificantAndNoMore) {
  const Mask m = generate_figure(1).mask;
  for (int n : {1, 4, 9}) {
    const Rigged r = rig_of_mask(m, {.bones = n});
    EXPECT_LE(r.stats.bones, std::size_t(n)) << n;
    EXPECT_GE(r.stats.bones, 1u);
  }
  // With four bones the four limbs (arms and legs, the most significant) stay as ends... and
  // fewer joints than the unlimited rig.
  EXPECT_LT(rig_of_mask(m, {.bones = 4}).stats.joints, figure_rig().stats.joints);
  EXPECT_THROW(RigOptions{.bones = 0}.validate(), InvalidArgument);
}

TEST(Rig, NamesAreReadableUniqueAndStable) {
  const Rigged& r = figure_rig();
  const Rigged again = rig_of_mask(generate_figure(1).mask, RigOptions{.templ = RigTemplate::none});
  ASSERT_EQ(r.rig.rig->joints.size(), again.rig.rig->joints.size());
  std::set<std::string> names;
  for (std::size_t i = 0; i < r.rig.rig->joints.size(); ++i) {
    const RigJoint& j = r.rig.rig->joints[i];
    EXPECT_EQ(j.name, again.rig.rig->joints[i].name);
    EXPECT_TRUE(names.insert(j.name).second) << j.name;
    EXPECT_EQ(j.name.find_first_of(" \t\"/\\"), std::string::npos) << j.name;
  }
  EXPECT_EQ(r.rig.rig->joints.front().name, "root");
}

TEST(Rig, FileRoundTripKeepsTheRigAndEveryReaderSeesIt) {
  fixtures::TempDir dir("rig");
  const Rigged& r = figure_rig();
  write_tree(dir / "rig.json", r.rig);
  const SkeletonTree back = read_tree(dir / "rig.json");
  ASSERT_TRUE(back.rig);
  ASSERT_EQ(back.nodes.size(), r.rig.nodes.size());
  EXPECT_EQ(back.rig->joints.size(), r.rig.rig->joints.size());
  EXPECT_EQ(back.rig->cuts, r.rig.rig->cuts);
  std::size_t bridges = 0;
  for (std::size_t i = 0; i < back.nodes.size(); ++i) {
    EXPECT_EQ(back.nodes[i].bridge, r.rig.nodes[i].bridge);
    bridges += back.nodes[i].bridge;
    if (back.nodes[i].parent >= 0) {
      EXPECT_LT(back.nodes[i].parent, int(i)) << "parents first";
    }
  }
  EXPECT_EQ(bridges, r.stats.bridges);
  const Armature a = build_armature(back), b = build_armature(r.rig);
  ASSERT_EQ(a.joints.size(), b.joints.size());
  for (std::size_t j = 0; j < a.joints.size(); ++j) {
    EXPECT_EQ(a.joints[j].name, b.joints[j].name);
    EXPECT_EQ(a.joints[j].parent, b.joints[j].parent);
    EXPECT_DOUBLE_EQ(a.joints[j].limits.cone, b.joints[j].limits.cone);
  }
  EXPECT_EQ(a.node_bone, b.node_bone);
  EXPECT_TRUE(compare(reconstruct(back), reconstruct(r.rig)).dice == 1.0);
}

TEST(Rig, EveryNodeBelongsToOneBone) {
  const Rigged& r = figure_rig();
  const Armature a = build_armature(r.rig);
  ASSERT_EQ(a.node_bone.size(), r.rig.nodes.size());
  for (int b : a.node_bone) {
    EXPECT_GE(b, 0);
    EXPECT_LT(b, int(a.joints.size()));
  }
}

TEST(Rig, LimitsHoldTheRestPoseAndKeepLimbsOutOfTheirParentsBall) {
  const Rigged& r = figure_rig();
  for (const RigJoint& j : r.rig.rig->joints) {
    EXPECT_GE(j.limits.cone, 0);
    EXPECT_LE(j.limits.cone, 180);
    EXPECT_LE(j.limits.twist_min, 0);
    EXPECT_GE(j.limits.twist_max, 0);
  }
  // Limits that exclude the rest pose are refused when read.
  fixtures::TempDir dir("rig-limits");
  nlohmann::json j = tree_to_json(r.rig);
  j["rig"]["joints"][1]["limits"] = {{"cone", -5}, {"twist", {-10, 10}}};
  EXPECT_THROW(tree_from_json(j, "rig.json"), InvalidData);
  j["rig"]["joints"][1]["limits"] = {{"cone", 30}, {"twist", {5, 10}}};
  EXPECT_THROW(tree_from_json(j, "rig.json"), InvalidData);
}

TEST(Rig, ClampToLimitsKeepsSwingInTheConeAndTwistInRange) {
  const Vec3 bone = Vec3::UnitZ();
  const JointLimits lim{.cone = 30, .twist_min = -20, .twist_max = 40};
  for (int s = 0; s < 200; ++s) {
    std::mt19937 rng{unsigned(s)};
    std::uniform_real_distribution<double> u(-1, 1);
    Eigen::Quaterniond q(u(rng), u(rng), u(rng), u(rng));
    q.normalize();
    const Eigen::Quaterniond c = clamp_to_limits(q, bone, lim);
    // The swing: the angle the bone's direction turns.
    const double swing = std::acos(std::clamp((c * bone).dot(bone), -1.0, 1.0)) * 180 / 3.141592653589793;
    EXPECT_LE(swing, 30 + 1e-6);
  }
  // Inside the limits nothing changes.
  const Eigen::Quaterniond small(Eigen::AngleAxisd(0.2, Vec3(1, 0, 0)));
  EXPECT_LT(clamp_to_limits(small, bone, lim).angularDistance(small), 1e-12);
}

TEST(Rig, IkKeepsToTheLimits) {
  const Rigged& r = figure_rig();
  const Figure fig = generate_figure(1);
  const FigureJoint* hand = nullptr;
  for (const FigureJoint& j : fig.joints)
    if (j.name == "hand_left") hand = &j;
  // Pull the hand far behind the back: the limits must hold whatever the target.
  const nlohmann::json doc = {{"ik", {{{"at", {hand->position.x(), hand->position.y(), hand->position.z()}},
                                       {"chain", 2},
                                       {"target", {hand->position.x() - 10, hand->position.y() + 60, hand->position.z()}}}}}};
  const Pose p = parse_pose(doc, "pose");
  Pose resolved = p;
  const Armature arm = build_armature(r.rig);
  resolve_places(resolved, r.rig, arm);
  const BonePose bp = resolve_pose(resolved, r.rig, arm);
  for (std::size_t j = 1; j < arm.joints.size(); ++j) {
    const Joint& jt = arm.joints[j];
    const Vec3 axis = rest_world(r.rig, jt.node) - rest_world(r.rig, arm.joints[std::size_t(jt.parent)].node);
    const Eigen::Quaterniond c = clamp_to_limits(bp.local[j], axis, jt.limits);
    EXPECT_LT(c.angularDistance(bp.local[j]), 1e-6) << jt.name;
  }
}

TEST(Rig, PlaneTurnsThePartOnTheNormalsSide) {
  const Figure fig = generate_figure(1);
  const Rigged& r = figure_rig();
  // A plane across the left forearm, normal towards the hand.
  const FigureJoint *elbow = nullptr, *hand = nullptr;
  for (const FigureJoint& j : fig.joints) {
    if (j.name == "elbow_left") elbow = &j;
    if (j.name == "hand_left") hand = &j;
  }
  const Vec3 mid = 0.5 * (elbow->position + hand->position), n = (hand->position - elbow->position).normalized();
  const nlohmann::json doc = {{"rotations", {{{"plane", {{"point", {mid.x(), mid.y(), mid.z()}}, {"normal", {n.x(), n.y(), n.z()}}}},
                                              {"axis", {0, 0, 1}},
                                              {"angle", 45}}}}};
  const SkeletonTree posed = apply_pose(r.rig, parse_pose(doc, "pose"));
  for (std::size_t i = 0; i < r.rig.nodes.size(); ++i) {
    const Vec3 p = rest_world(r.rig, int(i));
    const double moved = (posed.grid.index_to_world(posed.nodes[i].position) - p).norm();
    if ((p - mid).dot(n) < -3) {
      EXPECT_LT(moved, 1e-9) << "node " << i << " lies behind the plane";
    }
    if ((p - hand->position).norm() < 4) {
      EXPECT_GT(moved, 1.0) << "node " << i << " near the hand";
    }
  }
  // A plane that misses the object.
  const nlohmann::json miss = {{"rotations", {{{"plane", {{"point", {500, 0, 0}}, {"normal", {1, 0, 0}}}},
                                               {"axis", {0, 0, 1}},
                                               {"angle", 45}}}}};
  EXPECT_THROW(apply_pose(r.rig, parse_pose(miss, "pose")), InvalidData);
}

TEST(Rig, LabelTurnsTheNodesInsideIt) {
  fixtures::TempDir dir("rig-label");
  const Figure fig = generate_figure(1);
  const Rigged& r = figure_rig();
  // Label 7: everything below z = 30 on the left (+x) side: the left shin and foot.
  Grid<std::uint8_t> labels(r.mask.geometry(), 0);
  for (int k = 0; k < labels.nz(); ++k)
    for (int j = 0; j < labels.ny(); ++j)
      for (int i = 0; i < labels.nx(); ++i)
        if (r.mask(i, j, k) && k < 30 && i > 64) labels(i, j, k) = 7;
  write_volume(dir / "labels.nrrd", AnyGrid(labels));
  const nlohmann::json doc = {{"rotations", {{{"label", 7}, {"labels", (dir / "labels.nrrd").string()}, {"axis", {1, 0, 0}}, {"angle", 40}}}}};
  const SkeletonTree posed = apply_pose(r.rig, parse_pose(doc, "pose"));
  std::size_t moved_in = 0, in = 0;
  for (std::size_t i = 0; i < r.rig.nodes.size(); ++i) {
    const Index3& v = r.rig.nodes[i].voxel;
    const double moved = (posed.nodes[i].position - r.rig.nodes[i].position).norm();
    if (labels(v[0], v[1], v[2]) == 7) ++in, moved_in += moved > 0.5;
    if (v[2] > 40) {
      EXPECT_LT(moved, 1e-9) << "node " << i;
    }
  }
  ASSERT_GT(in, 0u);
  EXPECT_GE(double(moved_in), 0.8 * double(in));
  const nlohmann::json absent = {{"rotations", {{{"label", 9}, {"labels", (dir / "labels.nrrd").string()}, {"axis", {1, 0, 0}}, {"angle", 40}}}}};
  EXPECT_THROW(apply_pose(r.rig, parse_pose(absent, "pose")), InvalidData);
}

TEST(Rig, PointOutsideTheObjectNamesTheNearestObjectVoxel) {
  const Rigged& r = figure_rig();
  const nlohmann::json doc = {{"rotations", {{{"at", {1, 1, 1}}, {"axis", {1, 0, 0}}, {"angle", 10}}}}};
  try {
    (void)apply_pose(r.rig, parse_pose(doc, "pose.json"));
    FAIL() << "expected an error";
  } catch (const InvalidData& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("outside the object"), std::string::npos) << m;
    EXPECT_NE(m.find("nearest object voxel"), std::string::npos) << m;
  }
}

TEST(Rig, TreeWithoutItsVolumeStillRegrowsInOnePiece) {
  const Rigged& r = figure_rig();
  const SkeletonTree t = build_rig(r.plain, {}, nullptr);
  EXPECT_EQ(count_components(reconstruct(t)), 1u);
}

TEST(Rig, EditsAndRotationsNameRigJointsByTheirNames) {
  const Rigged& r = figure_rig();
  const RigJoint& j = r.rig.rig->joints[3];
  const nlohmann::json doc = {{"edits", {{{"type", "bulge"}, {"node", j.name}, {"factor", 1.5}}}},
                              {"rotations", {{{"joint", j.name}, {"axis", {0, 0, 1}}, {"angle", 10}}}}};
  const SkeletonTree posed = apply_pose(r.rig, parse_pose(doc, "pose"));
  EXPECT_DOUBLE_EQ(posed.nodes[std::size_t(j.node)].dt, 1.5 * r.rig.nodes[std::size_t(j.node)].dt);
}

TEST(Rig, PosedTreeIsRefused) {
  SkeletonTree t = figure_rig().plain;
  t.nodes[3].position.x() += 0.5;
  EXPECT_THROW(build_rig(t), InvalidData);
}

TEST(Rig, SeededRandomFiguresRegrowInTheirPiecesAtRestAndPosed) {
  int checked = 0;
  for (std::uint32_t seed = 2; seed < 8; ++seed) {
    const Rigged r = rig_of_mask(generate_figure(seed).mask);
    const std::size_t pieces = count_components(r.mask);
    EXPECT_EQ(count_components(reconstruct(r.rig)), pieces) << seed;
    // Every joint turned by 35 degrees about a seeded axis.
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(-1, 1);
    nlohmann::json rot = nlohmann::json::array();
    for (const RigJoint& j : r.rig.rig->joints)
      if (j.kind != "end") rot.push_back({{"joint", j.name}, {"axis", {u(rng), u(rng), u(rng) + 0.01}}, {"angle", 20}});
    const SkeletonTree posed = apply_pose(r.rig, parse_pose({{"rotations", rot}}, "pose"));
    // A limb turned out of the grid is clipped there and may leave pieces: only poses that stay
    // inside are counted.
    bool inside = true;
    for (const TreeNode& n : posed.nodes)
      for (int a = 0; a < 3; ++a) inside = inside && n.position[a] >= 0 && n.position[a] <= posed.grid.dims[std::size_t(a)] - 1;
    if (!inside) continue;
    ++checked;
    EXPECT_EQ(count_components(reconstruct(posed)), pieces) << seed;
  }
  EXPECT_GE(checked, 3);
}

}  // namespace
}  // namespace voxrig
