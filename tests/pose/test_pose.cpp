#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>

#include "pose_fixtures.hpp"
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

using fixtures::angle_deg;
using fixtures::chain;
using fixtures::insect;
using fixtures::insect_tree;
using fixtures::leg_animation;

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

TEST(Blend, ElbowKeepsMoreVolumeThanRigidBalls) {
  const ElbowStudy s = elbow_study(90.0);
  const double rigid = double(s.rigid.volume) / double(s.rest.volume);
  const double blended = double(s.blended.volume) / double(s.rest.volume);
  EXPECT_LT(rigid, 0.95);  // rigid balls pile up inside the bend
  EXPECT_GT(blended, rigid);
  EXPECT_GT(double(s.blended.faces), double(s.rigid.faces));  // the outside is rounded, not cut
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
