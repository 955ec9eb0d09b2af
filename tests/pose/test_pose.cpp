#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>

#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/dt/metric.hpp"
#include "voxrig/generate/shapes.hpp"
#include "voxrig/interchange/bvh.hpp"
#include "voxrig/interchange/gltf.hpp"
#include "voxrig/pose/animation.hpp"
#include "voxrig/pose/armature.hpp"
#include "elbow_study.hpp"
#include "voxrig/pose/limb.hpp"
#include "voxrig/pose/pose.hpp"
#include "voxrig/regrow/reconstruct.hpp"
#include "voxrig/skeleton/thinness.hpp"

using namespace voxrig;
using nlohmann::json;
using Eigen::Quaterniond;
namespace fs = std::filesystem;

namespace {
const Insect& insect() {
  static const Insect in = generate_insect();
  return in;
}
const SkeletonTree& insect_tree() {
  static const SkeletonTree t = build_skeleton_tree(extract_skeleton(insect().mask, {.thinness = 2.0}));
  return t;
}
using fixtures::chain;
double angle_deg(const Quaterniond& a, const Quaterniond& b) { return a.angularDistance(b) * 180 / std::numbers::pi; }
}  // namespace

TEST(Armature, InsectHasLegsAndAntennaeAsLimbs) {
  const SkeletonTree& t = insect_tree();
  const Armature a = build_armature(t);
  ASSERT_FALSE(a.joints.empty());
  EXPECT_EQ(a.joints[0].name, "root");
  std::set<std::string> names;
  int ends = 0;
  for (std::size_t j = 0; j < a.joints.size(); ++j) {
    names.insert(a.joints[j].name);
    if (j > 0) {
      EXPECT_LT(a.joints[j].parent, int(j));  // parents first
    }
    ends += a.joints[j].kind == JointKind::end;
  }
  EXPECT_EQ(names.size(), a.joints.size());  // unique names
  // Every foot is an end joint.
  for (const auto& leg : insect().legs) {
    double best = 1e9;
    for (const auto& j : a.joints)
      if (j.kind == JointKind::end) best = std::min(best, (t.nodes[std::size_t(j.node)].position - leg.foot).norm());
    EXPECT_LT(best, 4.0) << leg.name;
  }
  EXPECT_GE(ends, 8);   // 6 feet, 2 antennae (+ the abdomen's tip)
  EXPECT_LE(ends, 12);  // spurs of the body's medial surface are pruned
  // Every node is bound to a bone.
  for (int b : a.node_bone) {
    EXPECT_GE(b, 0);
    EXPECT_LT(b, int(a.joints.size()));
  }
  // Stable: the same tree gives the same armature.
  const Armature b = build_armature(t);
  ASSERT_EQ(a.joints.size(), b.joints.size());
  for (std::size_t j = 0; j < a.joints.size(); ++j) EXPECT_EQ(a.joints[j].name, b.joints[j].name);
}

TEST(Armature, BendsFollowTheTolerance) {
  SkeletonTree t = chain(30);
  for (int i = 15; i < 30; ++i) t.nodes[std::size_t(i)].position = Vec3(4 + 15, 8 + (i - 15), 8);  // an L
  for (auto& n : t.nodes) n.voxel = {int(n.position.x()), int(n.position.y()), int(n.position.z())};
  const Armature a = build_armature(t, {.tolerance = 1.0});
  ASSERT_EQ(a.joints.size(), 3u);  // root, the corner, the end
  EXPECT_EQ(a.joints[1].name, "bend_15");
  EXPECT_EQ(a.joints[2].name, "end_29");
}

TEST(Pose, RotationFormsAgree) {
  const Quaterniond q1 = parse_rotation(json{{"axis", {0, 0, 2}}, {"angle", 90}}, "t", "r");
  const Quaterniond q2 = parse_rotation(json{{"quaternion", {std::sqrt(0.5), 0, 0, std::sqrt(0.5)}}}, "t", "r");
  const Quaterniond q3 = parse_rotation(json{{"euler", {0, 0, 90}}, {"order", "XYZ"}}, "t", "r");
  EXPECT_LT(angle_deg(q1, q2), 1e-9);
  EXPECT_LT(angle_deg(q1, q3), 1e-9);
  // Order matters: XYZ = Rx Ry Rz.
  const Quaterniond e = parse_rotation(json{{"euler", {30, 40, 50}}, {"order", "ZXY"}}, "t", "r");
  const Quaterniond ref = Quaterniond(Eigen::AngleAxisd(30 * M_PI / 180, Vec3::UnitZ())) *
                          Quaterniond(Eigen::AngleAxisd(40 * M_PI / 180, Vec3::UnitX())) *
                          Quaterniond(Eigen::AngleAxisd(50 * M_PI / 180, Vec3::UnitY()));
  EXPECT_LT(angle_deg(e, ref), 1e-9);
  EXPECT_THROW(parse_rotation(json{{"axis", {0, 0, 0}}, {"angle", 10}}, "t", "r"), InvalidData);
  EXPECT_THROW(parse_rotation(json{{"euler", {1, 2, 3}}, {"order", "XXY"}}, "t", "r"), InvalidData);
  EXPECT_THROW(parse_rotation(json{{"angle", 10}}, "t", "r"), InvalidData);
  EXPECT_THROW(parse_rotation(json{{"axis", {1, 0, 0}}, {"angle", 10}, {"quaternion", {1, 0, 0, 0}}}, "t", "r"), InvalidData);
}

TEST(Pose, SingleLimbMatchesTheSpecFormula) {
  const SkeletonTree& t = insect_tree();
  const auto& leg = insect().legs.front();
  const LimbChoice c = find_limb(t, leg.hip, leg.foot);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(-M_PI / 3, Vec3::UnitX()).toRotationMatrix();
  SkeletonTree direct = t;
  rotate_limb(direct, c.joint, c.child, R);  // p' = J + R (p - J)
  Pose p;
  p.rotations.push_back({{c.joint, "t"}, NodeRef{c.child, "t"}, Quaterniond(R)});
  const SkeletonTree posed = apply_pose(t, p);
  for (std::size_t i = 0; i < t.nodes.size(); ++i) EXPECT_LT((posed.nodes[i].position - direct.nodes[i].position).norm(), 1e-9);
}

TEST(Pose, NestedRotationsComposeOutwardFromTheRoot) {
  const SkeletonTree t = chain(21);
  Pose p;
  const Quaterniond qz(Eigen::AngleAxisd(M_PI / 2, Vec3::UnitZ()));
  p.rotations.push_back({{5, "t"}, std::nullopt, qz});   // at node 5: everything beyond turns
  p.rotations.push_back({{15, "t"}, std::nullopt, qz});  // at node 15: in node 5's turned frame
  const SkeletonTree q = apply_pose(t, p);
  // Node 15 went to (9, 18); node 20 another quarter turn about it: 5 further along -x.
  EXPECT_LT((q.nodes[15].position - Vec3(9, 18, 8)).norm(), 1e-9);
  EXPECT_LT((q.nodes[20].position - Vec3(4, 18, 8)).norm(), 1e-9);
  EXPECT_LT((q.nodes[3].position - Vec3(7, 8, 8)).norm(), 1e-12);  // before the joint: unmoved
}

TEST(Pose, RadiusEditsAndNewLimbs) {
  const SkeletonTree t = chain(31);
  Pose p = parse_pose(json::parse(R"({"edits": [
      {"type": "bulge", "node": 10, "factor": 2.0, "falloff": 4},
      {"type": "pinch", "node": 25, "factor": 0.5},
      {"type": "ripple", "from": 0, "to": 8, "amplitude": 0.5, "wavelength": 8},
      {"type": "add_limb", "from": 30, "to": [34, 20, 8], "tip_radius": 3}]})"), "p.json");
  const SkeletonTree q = apply_pose(t, p);
  EXPECT_DOUBLE_EQ(q.nodes[10].dt, 12.0);                    // centre doubled
  EXPECT_GT(q.nodes[12].dt, 6.0);                            // fall-off
  EXPECT_LT(q.nodes[12].dt, 12.0);
  EXPECT_DOUBLE_EQ(q.nodes[15].dt, 6.0);                     // outside the fall-off
  EXPECT_DOUBLE_EQ(q.nodes[25].dt, 3.0);                     // pinched
  EXPECT_NEAR(q.nodes[2].dt, 6.0 * 1.5, 1e-9);               // ripple crest at s = 2
  EXPECT_NEAR(q.nodes[6].dt, 6.0 * 0.5, 1e-9);               // trough at s = 6
  ASSERT_GT(q.nodes.size(), t.nodes.size());                 // the new limb
  EXPECT_LT((q.nodes.back().position - Vec3(34, 20, 8)).norm(), 1e-9);
  EXPECT_DOUBLE_EQ(q.nodes.back().dt, 3.0);
  EXPECT_EQ(q.nodes[t.nodes.size()].parent, 30);
  const Mask m = reconstruct(q);
  EXPECT_TRUE(m(34, 19, 8));  // the new limb regrows
}

TEST(Pose, InverseKinematicsReachesTheTarget) {
  const SkeletonTree t = chain(31);
  Pose p = parse_pose(json::parse(R"({"rotations": [{"joint": 10, "axis": [0,0,1], "angle": 1}],
      "ik": [{"end": "end_30", "chain": 2, "target": [24, 18, 8]}]})"), "p.json");
  const SkeletonTree q = apply_pose(t, p);
  EXPECT_LT((q.nodes[30].position - Vec3(24, 18, 8)).norm(), 1e-3);
  // Bone lengths are kept.
  EXPECT_NEAR((q.nodes[30].position - q.nodes[10].position).norm(), 20.0, 1e-6);
  EXPECT_NEAR((q.nodes[10].position - q.nodes[0].position).norm(), 10.0, 1e-9);
  // Out of reach: the chain points at the target.
  Pose far = parse_pose(json::parse(R"({"ik": [{"end": "end_30", "chain": 1, "target": [4, 100, 8]}]})"), "p.json");
  const SkeletonTree f = apply_pose(t, far);
  const Vec3 dir = (f.nodes[30].position - f.nodes[0].position).normalized();
  EXPECT_GT(dir.y(), 0.999);
}

TEST(Pose, BadReferencesNameTheFileAndPlace) {
  const SkeletonTree& t = insect_tree();
  auto expect_bad = [&](const char* text, const char* where) {
    try {
      apply_pose(t, parse_pose(json::parse(text), "p.json"));
      FAIL() << "accepted " << text;
    } catch (const InvalidData& e) {
      EXPECT_NE(std::string(e.what()).find("p.json"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(where), std::string::npos) << e.what();
    }
  };
  expect_bad(R"({"rotations": [{"joint": "knee_9", "axis": [1,0,0], "angle": 5}]})", "unknown joint");
  expect_bad(R"({"rotations": [{"joint": 99999, "axis": [1,0,0], "angle": 5}]})", "not a node");
  expect_bad(R"({"rotations": [{"joint": 5, "child": 400, "axis": [1,0,0], "angle": 5}]})", "not adjacent");
  expect_bad(R"({"rotations": [{"joint": 5, "axis": [0,0,0], "angle": 5}]})", "rotations[0].axis");
  expect_bad(R"({"rotations": [{"joint": 5, "axis": [1,0,0], "angle": "x"}]})", "rotations[0].angle");
  expect_bad(R"({"rotation": []})", "unknown field");
  expect_bad(R"({"edits": [{"type": "melt", "node": 3}]})", "edits[0].type");
  expect_bad(R"({"edits": [{"type": "bulge", "node": 3, "factor": 0.5}]})", "edits[0].factor");
}

TEST(Animation, InterpolationModes) {
  const SkeletonTree t = chain(21);
  auto anim = [&](const char* interp) {
    return parse_animation(json::parse(std::string(R"({"format": "voxrig-animation", "fps": 10, "interpolation": ")") + interp +
                                       R"(", "keyframes": [{"time": 0, "pose": {}},
          {"time": 1, "pose": {"rotations": [{"joint": 10, "axis": [0,0,1], "angle": 90}]}}]})"),
                           "a.json", ".");
  };
  for (const char* mode : {"linear", "step", "smooth"}) {
    const Animation a = anim(mode);
    const Rig rig = make_rig(t, a);
    const Clip c = bake(a, rig);
    ASSERT_EQ(c.frames(), 11);
    const int j = rig.armature.joint_of_node(10);
    const int bone = rig.armature.child_joints()[std::size_t(j)].front();
    const double mid = angle_deg(Quaterniond::Identity(), c.local[5][std::size_t(bone)]);
    const double q1 = angle_deg(Quaterniond::Identity(), c.local[2][std::size_t(bone)]);
    const double end = angle_deg(Quaterniond::Identity(), c.local[10][std::size_t(bone)]);
    EXPECT_NEAR(end, 90, 1e-9) << mode;
    const std::string m = mode;
    const double want_mid = m == "step" ? 0 : 45;
    const double want_q1 = m == "linear" ? 18 : m == "step" ? 0 : 90 * (0.04 * 3 - 2 * 0.008);
    EXPECT_NEAR(mid, want_mid, 1e-9) << mode;
    EXPECT_NEAR(q1, want_q1, 1e-9) << mode;
  }
}

TEST(Animation, KeyframesOutOfOrderAreRejected) {
  EXPECT_THROW(parse_animation(json::parse(R"({"format": "voxrig-animation", "keyframes": [{"time": 1, "pose": {}}, {"time": 0.5, "pose": {}}]})"),
                               "a.json", "."),
               InvalidData);
  EXPECT_THROW(parse_animation(json::parse(R"({"format": "voxrig-animation", "keyframes": []})"), "a.json", "."), InvalidData);
  EXPECT_THROW(parse_animation(json::parse(R"({"format": "other", "keyframes": [{"time": 0, "pose": {}}]})"), "a.json", "."), InvalidData);
}

namespace {
Animation leg_animation(const SkeletonTree& t) {
  const auto& leg = insect().legs.front();
  const LimbChoice c = find_limb(t, leg.hip, leg.foot);
  Animation a;
  a.fps = 12;
  Keyframe k0, k1, k2;
  k1.time = 0.5, k2.time = 1.0;
  k1.pose.rotations.push_back({{c.joint, "t"}, NodeRef{c.child, "t"}, Quaterniond(Eigen::AngleAxisd(-1.0, Vec3::UnitX()))});
  k2.pose.rotations.push_back({{c.joint, "t"}, NodeRef{c.child, "t"}, Quaterniond(Eigen::AngleAxisd(0.7, Vec3(0.3, 0.5, 0.8).normalized()))});
  k2.pose.rotations.push_back({{0, "t"}, std::nullopt, Quaterniond(Eigen::AngleAxisd(0.2, Vec3::UnitZ()))});
  k2.pose.root_translation = Vec3(3, -2, 1);
  a.keys = {k0, k1, k2};
  return a;
}

void expect_same_clip(const Clip& a, const Clip& b, double tol_deg, double tol_mm) {
  ASSERT_EQ(a.frames(), b.frames());
  EXPECT_NEAR(a.fps, b.fps, 1e-6);
  for (int f = 0; f < a.frames(); ++f) {
    ASSERT_EQ(a.local[std::size_t(f)].size(), b.local[std::size_t(f)].size());
    for (std::size_t j = 0; j < a.local[std::size_t(f)].size(); ++j)
      ASSERT_LT(angle_deg(a.local[std::size_t(f)][j], b.local[std::size_t(f)][j]), tol_deg) << "frame " << f << " joint " << j;
    EXPECT_LT((a.root[std::size_t(f)] - b.root[std::size_t(f)]).norm(), tol_mm);
  }
}
}  // namespace

TEST(Interchange, BvhRoundTripIsExactForRotations) {
  const SkeletonTree& t = insect_tree();
  const Animation a = leg_animation(t);
  const Rig rig = make_rig(t, a);
  const Clip clip = bake(a, rig);
  const fixtures::TempDir d("bvh");
  const fs::path p = d / "clip.bvh";
  write_bvh(p, rig, clip);
  const ImportedClip back = read_bvh(p, t);
  ASSERT_EQ(back.rig.armature.joints.size(), rig.armature.joints.size());
  expect_same_clip(clip, back.clip, 1e-7, 1e-7);
}

TEST(Interchange, GltfRoundTripIsExactForRotations) {
  const SkeletonTree& t = insect_tree();
  const Animation a = leg_animation(t);
  const Rig rig = make_rig(t, a);
  const Clip clip = bake(a, rig);
  const fixtures::TempDir d("glb");
  const fs::path p = d / "clip.glb";
  write_gltf(p, rig, clip);
  const ImportedClip back = read_gltf(p, t);
  expect_same_clip(clip, back.clip, 2e-4, 1e-3);  // float32 storage
  // The re-imported animation regrows the same frames but for voxels that float32 storage can
  // flip: those within the norm's Lipschitz bound (sqrt(11) for <3,4,5>) times the largest centre
  // shift of some ball's boundary. Any other difference is a real error.
  const ChamferNorm N(ChamferWeights::borgefors345());
  for (int f = 0; f < clip.frames(); ++f) {
    const SkeletonTree ta = frame_tree(rig, clip, f), tb = frame_tree(back.rig, back.clip, f);
    ASSERT_EQ(ta.nodes.size(), tb.nodes.size());
    double shift = 0;
    for (std::size_t i = 0; i < ta.nodes.size(); ++i)
      shift = std::max(shift, (ta.nodes[i].position - tb.nodes[i].position).norm());
    EXPECT_LT(shift, 1e-3) << "frame " << f;
    const double eps = std::sqrt(11.0) * shift + 1e-9;
    const Mask a = reconstruct(ta), b = reconstruct(tb);
    for (int k = 0; k < a.nz(); ++k)
      for (int j = 0; j < a.ny(); ++j)
        for (int i = 0; i < a.nx(); ++i) {
          if (a(i, j, k) == b(i, j, k)) continue;
          bool on_boundary = false;
          for (const TreeNode& n : ta.nodes) {
            const Vec3 d = Vec3(i, j, k) - n.position;
            if (std::abs(N(d.x(), d.y(), d.z()) - n.dt) <= eps) on_boundary = true;
          }
          EXPECT_TRUE(on_boundary) << "frame " << f << " voxel " << i << "," << j << "," << k << " differs away from every boundary";
        }
  }
}

TEST(Interchange, AnotherArmatureIsRejected) {
  const SkeletonTree& t = insect_tree();
  const Animation a = leg_animation(t);
  const Rig rig = make_rig(t, a);
  const fixtures::TempDir d("other-armature");
  const fs::path p = d / "other.bvh";
  write_bvh(p, rig, bake(a, rig));
  const SkeletonTree other = build_skeleton_tree(extract_skeleton(generate_ellipsoid(), {.thinness = 2.0}));
  try {
    read_bvh(p, other);
    FAIL();
  } catch (const InvalidData& e) {
    EXPECT_NE(std::string(e.what()).find("different armature"), std::string::npos) << e.what();
  }
  // A malformed file names its line.
  std::ofstream(p) << "HIERARCHY\nROOT root\n{\n  OFFSET 1 2\n}\n";
  try {
    read_bvh(p, t);
    FAIL();
  } catch (const InvalidData& e) {
    EXPECT_NE(std::string(e.what()).find("line"), std::string::npos) << e.what();
  }
  const fs::path g = d / "bad.glb";
  std::ofstream(g) << "glTF garbage";
  EXPECT_THROW(read_gltf(g, t), InvalidData);
}

TEST(Blend, ElbowKeepsMoreVolumeThanRigidBalls) {
  const ElbowStudy s = elbow_study(90.0);
  const double rigid = double(s.rigid.volume) / double(s.rest.volume);
  const double blended = double(s.blended.volume) / double(s.rest.volume);
  EXPECT_LT(rigid, 0.95);  // rigid balls pile up inside the bend
  EXPECT_GT(blended, rigid);
  EXPECT_GT(double(s.blended.faces), double(s.rigid.faces));  // the outside is rounded, not cut
}

TEST(Interchange, NonFiniteNumbersInAnAnimationAreRejected) {
  const SkeletonTree& t = insect_tree();
  const Animation a = leg_animation(t);
  const Rig rig = make_rig(t, a);
  const fixtures::TempDir d("nan");
  const fs::path p = d / "nan.bvh";
  write_bvh(p, rig, bake(a, rig));
  std::ifstream in(p);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  text.replace(text.rfind(' ') + 1, std::string::npos, "nan\n");  // the last value of the last frame
  std::ofstream(p) << text;
  try {
    read_bvh(p, t);
    FAIL();
  } catch (const InvalidData& e) {
    EXPECT_NE(std::string(e.what()).find("line"), std::string::npos) << e.what();
  }
}

// A Euclidean tree (radii in mm) gives the insect's limbs too: spur pruning and joint blending
// measure radii in the tree's own unit.
TEST(Armature, EuclideanTreeFindsTheSameLimbs) {
  const Metric e = Metric::for_grid(MetricKind::euclidean, insect().mask.geometry());
  const SkeletonTree t = build_skeleton_tree(extract_skeleton(insect().mask, {.thinness = 0.7, .metric = MetricKind::euclidean}));
  ASSERT_EQ(t.metric, e);
  const Armature a = build_armature(t);
  int ends = 0;
  for (const auto& j : a.joints) ends += j.kind == JointKind::end;
  for (const auto& leg : insect().legs) {
    double best = 1e9;
    for (const auto& j : a.joints)
      if (j.kind == JointKind::end) best = std::min(best, (t.nodes[std::size_t(j.node)].position - leg.foot).norm());
    EXPECT_LT(best, 4.0) << leg.name;
  }
  EXPECT_GE(ends, 8);
  EXPECT_LE(ends, 14);
}

// Regression: spur pruning measured Euclidean radii (mm) as chamfer units (a third of a voxel),
// so a 5 mm spur on a limb of radius 6 mm survived the 1.5-radius rule as a joint.
TEST(Armature, SpurPruningUsesTheTreesRadiusUnit) {
  SkeletonTree t = fixtures::chain(21);
  t.metric = Metric::for_grid(MetricKind::euclidean, t.grid);  // radius 6 means 6 mm
  for (int s = 1; s <= 5; ++s) {
    TreeNode n;
    n.voxel = {14, 8 + s, 8};
    n.position = Vec3(14, 8 + s, 8);
    n.dt = 3;
    n.parent = s == 1 ? 10 : int(t.nodes.size()) - 1;
    t.nodes.push_back(n);
  }
  const Armature a = build_armature(t);
  int ends = 0;
  for (const auto& j : a.joints) ends += j.kind == JointKind::end;
  EXPECT_EQ(ends, 1);  // only the chain's far end: the spur is pruned
}

TEST(PoseNames, EditsResolveJointNamesThatJointsLists) {
  // Edits resolved node ids only: "end_84" was an unknown joint although 'voxrig joints' lists it.
  const SkeletonTree& t = insect_tree();
  const Armature arm = build_armature(t);
  const Joint& end = *std::find_if(arm.joints.begin(), arm.joints.end(), [](const Joint& j) { return j.kind == JointKind::end; });
  const Joint& bend = *std::find_if(arm.joints.begin(), arm.joints.end(), [](const Joint& j) { return j.kind == JointKind::bend; });
  const Pose p = parse_pose(json{{"edits",
                                  {{{"type", "pinch"}, {"node", bend.name}, {"factor", 0.5}},
                                   {{"type", "ripple"}, {"from", "root"}, {"to", end.name}, {"amplitude", 0.2}, {"wavelength", 8}}}}},
                            "pose.json");
  const SkeletonTree posed = apply_pose(t, p);
  EXPECT_NEAR(posed.nodes[std::size_t(bend.node)].dt, 0.5 * t.nodes[std::size_t(bend.node)].dt, 1e-9);
  EXPECT_EQ(resolve_edit_node(p.edits[1].to.value(), t), end.node);
  EXPECT_EQ(resolve_edit_node(p.edits[1].node, t), arm.joints[0].node);
  const Pose unknown = parse_pose(json{{"edits", {{{"type", "scale"}, {"node", "elbow"}, {"factor", 2}}}}}, "pose.json");
  EXPECT_THROW(apply_pose(t, unknown), InvalidData);
  const Pose out_of_range = parse_pose(json{{"edits", {{{"type", "scale"}, {"node", "end_999999"}, {"factor", 2}}}}}, "pose.json");
  EXPECT_THROW(apply_pose(t, out_of_range), InvalidData);
}

TEST(PoseNames, RotationNamesSurviveExtraJointsAddedByNodeIds) {
  // A rotation by node id made that node a joint, which renamed or dropped bends below it: a
  // name 'voxrig joints' listed became unknown in the same pose file.
  const SkeletonTree& t = insect_tree();
  const Armature arm = build_armature(t);
  for (const Joint& j : arm.joints) {
    if (j.kind != JointKind::bend || j.parent <= 0) continue;
    const int above = t.nodes[std::size_t(j.node)].parent;  // a node between j and its parent joint
    const Pose p = parse_pose(json{{"rotations",
                                    {{{"joint", above}, {"axis", {1, 0, 0}}, {"angle", 5}},
                                     {{"joint", j.name}, {"axis", {1, 0, 0}}, {"angle", 5}}}}},
                              "pose.json");
    EXPECT_NO_THROW(apply_pose(t, p)) << j.name;
  }
}

TEST(PoseLimits, NewLimbEndingOutsideTheGridIsRefusedUpFront) {
  // A tip at x = 5,000,000 made 5 million nodes and took 7 GB before anything was checked.
  const SkeletonTree& t = insect_tree();
  const Pose far = parse_pose(json{{"edits", {{{"type", "add_limb"}, {"from", 0}, {"to", {5000000, 60, 60}}}}}}, "pose.json");
  try {
    apply_pose(t, far);
    FAIL();
  } catch (const InvalidData& e) {
    EXPECT_NE(std::string(e.what()).find("outside"), std::string::npos) << e.what();
  }
  const Pose fat = parse_pose(json{{"edits", {{{"type", "add_limb"}, {"from", 0}, {"to", {10, 60, 60}}, {"tip_radius", 1e9}}}}}, "pose.json");
  EXPECT_THROW(apply_pose(t, fat), InvalidData);
  const Pose fine = parse_pose(json{{"edits", {{{"type", "add_limb"}, {"from", 0}, {"to", {5, 60, 60}}}}}}, "pose.json");
  EXPECT_GT(apply_pose(t, fine).nodes.size(), t.nodes.size());
}
