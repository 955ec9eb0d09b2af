#include "voxrig/interchange/retarget.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <fstream>
#include <sstream>

#include <Eigen/SVD>

#include "common.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/pose/armature.hpp"

namespace voxrig {

using Eigen::Matrix3d;
using Eigen::Quaterniond;

namespace interchange {

namespace {

using Pairs = std::initializer_list<std::pair<const char*, const char*>>;

// Tail joint -> Rigify segment: the trunk's as given, each limb's on both sides ("knee" ->
// "thigh" gives knee.L -> thigh.L; a '%' in the joint is where its side goes: "toe%.tip").
std::map<std::string, std::string> segment_table(Pairs trunk, Pairs limbs) {
  std::map<std::string, std::string> r;
  for (const auto& [joint, segment] : trunk) r[joint] = segment;
  for (const std::string side : {".L", ".R"})
    for (const auto& [joint, segment] : limbs) {
      std::string j = joint;
      const auto at = j.find('%');
      j = at == std::string::npos ? j + side : j.replace(at, 1, side);
      r[j] = segment + side;
    }
  return r;
}

}  // namespace

const std::map<std::string, std::string>& rigify_segments() {
  static const std::map<std::string, std::string> m = segment_table(
      {{"spine", "spine"}, {"spine.1", "spine.001"}, {"chest", "spine.002"}, {"neck", "spine.003"}, {"head", "spine.004"},
       {"head.tip", "spine.006"}},
      {{"clavicle", "clavicle_root"}, {"shoulder", "shoulder"}, {"elbow", "upper_arm"}, {"wrist", "forearm"},
       {"hand%.tip", "hand"}, {"hip", "pelvis"}, {"knee", "thigh"}, {"ankle", "shin"}, {"toe", "foot"},
       {"toe%.tip", "toe"},
       // Fingers (--detail hands): the palm's bone to each knuckle, then the three phalanges.
       {"thumb%.1", "thumb_root"}, {"thumb%.2", "thumb.01"}, {"thumb%.3", "thumb.02"}, {"thumb%.tip", "thumb.03"},
       {"index%.1", "palm.01"}, {"index%.2", "f_index.01"}, {"index%.3", "f_index.02"}, {"index%.tip", "f_index.03"},
       {"middle%.1", "palm.02"}, {"middle%.2", "f_middle.01"}, {"middle%.3", "f_middle.02"},
       {"middle%.tip", "f_middle.03"}, {"ring%.1", "palm.03"}, {"ring%.2", "f_ring.01"}, {"ring%.3", "f_ring.02"},
       {"ring%.tip", "f_ring.03"}, {"pinky%.1", "palm.04"}, {"pinky%.2", "f_pinky.01"}, {"pinky%.3", "f_pinky.02"},
       {"pinky%.tip", "f_pinky.03"}});
  return m;
}

const std::map<std::string, std::string>& rigify_quadruped_segments() {
  // After the wolf metarig, whose spine runs from the tail's tip (spine) to the head (spine.011):
  // the trunk is spine.004 on, the neck spine.009, the head spine.011.
  static const std::map<std::string, std::string> m = [] {
    std::map<std::string, std::string> r = segment_table(
        {{"spine", "spine.004"}, {"chest", "spine.005"}, {"neck", "spine.008"}, {"head", "spine.009"},
         {"head.tip", "spine.011"}, {"tail", "tail"}, {"tail.tip", "tail.tip"}},
        {{"shoulder", "shoulder"}, {"elbow", "front_thigh"}, {"wrist", "front_shin"}, {"front_toe", "front_foot"},
         {"front_toe%.tip", "front_toe"}, {"hip", "pelvis"}, {"knee", "thigh"}, {"ankle", "shin"}, {"toe", "foot"},
         {"toe%.tip", "toe"}});
    for (int k = 1; k <= 16; ++k) {
      const std::string n = std::to_string(k);
      r["tail." + n] = "tail." + std::string(3 - std::min<std::size_t>(3, n.size()), '0') + n;  // tail.001
    }
    return r;
  }();
  return m;
}

const std::vector<std::pair<std::string, std::string>>& mixamo_fingers() {
  static const std::vector<std::pair<std::string, std::string>> f{
      {"Thumb", "thumb"}, {"Index", "index"}, {"Middle", "middle"}, {"Ring", "ring"}, {"Pinky", "pinky"}};
  return f;
}

}  // namespace interchange

JointMap read_joint_map(const std::filesystem::path& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw IoError("cannot open '" + path.string() + "'");
  std::stringstream ss;
  ss << f.rdbuf();
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(ss.str());
  } catch (const nlohmann::json::parse_error& e) {
    throw InvalidData(path.string() + ": not JSON (" + std::string(e.what()) + ")");
  }
  if (!j.is_object()) throw InvalidData(path.string() + ": a joint map is a JSON object {source joint: rig joint}");
  JointMap m;
  for (const auto& [k, v] : j.items()) {
    if (!v.is_string()) throw InvalidData(path.string() + ": joint '" + k + "' maps to a non-string");
    m[k] = v.get<std::string>();
  }
  if (m.empty()) throw InvalidData(path.string() + ": the joint map is empty");
  return m;
}

const std::map<std::string, JointMap>& builtin_joint_maps() {
  static const std::map<std::string, JointMap> maps = [] {
    std::map<std::string, JointMap> m;
    JointMap mixamo{{"Hips", "pelvis"}, {"Spine", "spine"}, {"Spine1", "spine.1"}, {"Spine2", "chest"},
                    {"Neck", "neck"}, {"Head", "head"}};
    JointMap cmu{{"Hips", "pelvis"}, {"LowerBack", "spine"}, {"Spine", "spine.1"}, {"Spine1", "chest"},
                 {"Neck", "neck"}, {"Neck1", "head"}};
    // Rigify's bones are named for the segment they span; they map to the rig's bone of that
    // segment, named for its tail joint ("forearm.L" is the bone from the elbow to the wrist).
    JointMap rigify{{"root", "pelvis"}};
    for (const auto& [tail, segment] : interchange::rigify_segments()) rigify[segment] = tail;
    // The wolf metarig's names: a quadruped's clip (its spine.008 is the chest's bone, not the
    // humanoid's spine.003 neck) onto a quadruped rig.
    JointMap rigify_quadruped{{"root", "pelvis"}};
    for (const auto& [tail, segment] : interchange::rigify_quadruped_segments()) rigify_quadruped[segment] = tail;
    for (const auto& [side, S] : {std::pair<std::string, std::string>{"Left", ".L"}, {"Right", ".R"}}) {
      for (JointMap* x : {&mixamo, &cmu}) {
        (*x)[side + "Shoulder"] = "clavicle" + S;
        (*x)[side + "Arm"] = "shoulder" + S;
        (*x)[side + "ForeArm"] = "elbow" + S;
        (*x)[side + "Hand"] = "wrist" + S;
        (*x)[side + "UpLeg"] = "hip" + S;
        (*x)[side + "Leg"] = "knee" + S;
        (*x)[side + "Foot"] = "ankle" + S;
        (*x)[side + "ToeBase"] = "toe" + S;
      }
      // Mixamo's fingers: LeftHandIndex1 turns the index about its knuckle (index.L.1).
      for (const auto& [finger, name] : interchange::mixamo_fingers())
        for (int k = 1; k <= 3; ++k) mixamo[side + "Hand" + finger + std::to_string(k)] = name + S + "." + std::to_string(k);
    }
    m["mixamo"] = mixamo;
    m["cmu"] = cmu;
    m["rigify"] = rigify;
    m["rigify_quadruped"] = rigify_quadruped;
    return m;
  }();
  return maps;
}

namespace {

// "mixamorig:LeftArm" -> "LeftArm", "DEF-forearm.L" -> "forearm.L".
std::string plain_name(const std::string& n) {
  std::string s = n;
  if (const auto c = s.rfind(':'); c != std::string::npos) s = s.substr(c + 1);
  for (const char* pre : {"DEF-", "ORG-", "MCH-"})
    if (s.rfind(pre, 0) == 0) s = s.substr(std::string(pre).size());
  return s;
}

// A humanoid template's clavicle joint, whose bone to the shoulder is the shoulder girdle's.
bool is_girdle(const std::string& joint) { return joint == "clavicle.L" || joint == "clavicle.R"; }

// The rotation that best takes the points a to the points b about their centroids (Kabsch).
Matrix3d kabsch(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  Vec3 ca = Vec3::Zero(), cb = Vec3::Zero();
  for (std::size_t i = 0; i < a.size(); ++i) ca += a[i], cb += b[i];
  ca /= double(a.size()), cb /= double(b.size());
  Matrix3d H = Matrix3d::Zero();
  for (std::size_t i = 0; i < a.size(); ++i) H += (a[i] - ca) * (b[i] - cb).transpose();
  Eigen::JacobiSVD<Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Matrix3d D = Matrix3d::Identity();
  if ((svd.matrixV() * svd.matrixU().transpose()).determinant() < 0) D(2, 2) = -1;
  return svd.matrixV() * D * svd.matrixU().transpose();
}

}  // namespace

Retargeted retarget(const SourceClip& src, const SkeletonTree& rest, const RetargetOptions& opt) {
  if (src.frames() == 0 || src.names.empty()) throw InvalidData(src.source + ": the clip has no frames");
  Retargeted out;
  out.rig.tree = rest;
  out.rig.armature = build_armature(rest);
  const Armature& arm = out.rig.armature;
  const std::size_t ns = src.names.size(), nj = arm.joints.size();
  // 1. Names.
  std::vector<int> src_of(nj, -1);            // rig joint -> its topmost source joint
  std::vector<std::vector<int>> also(nj);      // rig joint -> every source joint mapped to it
  std::vector<int> bone_src(nj, -1);           // bone maps: rig bone (by tail joint) -> source joint
  // A pivot map sends a source joint to the rig joint it turns about; a bone map (Rigify's
  // segment names, the rig's own exported names) to the rig bone it is, whose head is the pivot.
  auto apply = [&](const JointMap& m, bool strict, const std::string& label, bool bones) {
    std::fill(src_of.begin(), src_of.end(), -1);
    std::fill(bone_src.begin(), bone_src.end(), -1);
    for (auto& a : also) a.clear();
    std::vector<std::pair<std::string, std::string>> mapped;
    for (std::size_t s = 0; s < ns; ++s) {
      const std::string& name = src.names[s];
      auto it = m.find(name);
      if (it == m.end()) it = m.find(plain_name(name));
      if (it == m.end()) continue;
      const int j = arm.find(it->second);
      if (j < 0) {
        if (strict)
          throw InvalidData(label + ": joint '" + it->second + "' (for '" + name + "') is not a joint of the rig");
        continue;
      }
      // Several source joints may pivot about one rig joint (a Rigify clip's spine and pelvis.L
      // bones both turn about the pelvis): each of the rig joint's bones takes the one above its
      // own tail (below), the topmost stands for the joint itself.
      int pivot = j;
      if (bones) {
        if (bone_src[std::size_t(j)] >= 0) continue;  // the topmost source of a bone wins
        bone_src[std::size_t(j)] = int(s);
        pivot = arm.joints[std::size_t(j)].parent < 0 ? j : arm.joints[std::size_t(j)].parent;
        if (pivot == j) bone_src[std::size_t(j)] = -1;  // the root: it stands for the joint itself
      }
      if (src_of[std::size_t(pivot)] < 0) src_of[std::size_t(pivot)] = int(s);
      also[std::size_t(pivot)].push_back(int(s));
      mapped.push_back({name, it->second});
    }
    return mapped;
  };
  if (opt.map) {
    out.mapped = apply(*opt.map, true, "--map", false);
    out.map = "--map";
  } else {
    // The rig's own names, as voxrig export writes them: a joint per bone, named for its tail.
    JointMap own;
    for (const Joint& j : arm.joints) own[j.name] = j.name;
    std::vector<std::pair<std::string, JointMap>> tries(builtin_joint_maps().begin(), builtin_joint_maps().end());
    tries.push_back({"rig", own});
    auto is_bone_map = [](const std::string& name) { return name == "rigify" || name == "rigify_quadruped" || name == "rig"; };
    std::size_t best = 0;
    for (const auto& [name, m] : tries) {
      auto mp = apply(m, false, name, is_bone_map(name));
      if (mp.size() > best) best = mp.size(), out.mapped = mp, out.map = name;
    }
    if (best > 0)
      for (const auto& [name, m] : tries)
        if (name == out.map) apply(m, false, name, is_bone_map(name));
  }
  if (out.mapped.empty()) {
    std::string names;
    for (std::size_t s = 0; s < ns && s < 8; ++s) names += (s ? ", " : "") + src.names[s];
    if (ns > 8) names += ", ...";
    throw InvalidData(src.source + ": no joint of the clip (" + names + ") matches the rig's joints through " +
                      (opt.map ? std::string("--map") : std::string("the Mixamo, CMU, Rigify or the rig's own names")));
  }
  for (std::size_t s = 0; s < ns; ++s)
    if (std::none_of(also.begin(), also.end(), [&](const std::vector<int>& a) {
          return std::find(a.begin(), a.end(), int(s)) != a.end();
        }))
      out.skipped.push_back(src.names[s]);
  // 2. Frames: Kabsch on the mapped joints' rest positions.
  std::vector<Vec3> a, b;
  for (std::size_t j = 0; j < nj; ++j)
    if (src_of[j] >= 0) a.push_back(src.rest[std::size_t(src_of[j])]), b.push_back(rest_world(rest, arm.joints[j].node));
  Matrix3d A = Matrix3d::Identity();
  if (a.size() >= 3) A = kabsch(a, b);
  const Quaterniond qA(A);
  // The source joint of each rig joint or of its nearest mapped joint below (for directions).
  const auto kids = arm.child_joints();
  std::vector<int> below(nj, -1);
  for (std::size_t j = nj; j-- > 0;) {
    if (src_of[j] >= 0) {
      below[j] = src_of[j];
      continue;
    }
    for (int c : kids[j])
      if (below[std::size_t(c)] >= 0) {
        below[j] = below[std::size_t(c)];
        break;
      }
  }
  auto src_is_above = [&](int up, int s) {
    for (; s >= 0; s = src.parents[std::size_t(s)])
      if (s == up) return true;
    return false;
  };
  std::vector<int> src_kids(ns, 0);
  for (std::size_t s = 0; s < ns; ++s)
    if (src.parents[s] >= 0) ++src_kids[std::size_t(src.parents[s])];
  // 3. Per-bone alignment of the rest directions.
  std::vector<Quaterniond> align(nj, Quaterniond::Identity());
  std::vector<int> head_src(nj, -1);  // the source joint a bone turns with
  for (std::size_t j = 1; j < nj; ++j) {
    const int J = arm.joints[j].parent;
    head_src[j] = J >= 0 ? src_of[std::size_t(J)] : -1;
    if (J >= 0 && below[j] >= 0)
      for (int c : also[std::size_t(J)])  // the deepest of them above this bone's tail
        if (src_is_above(c, below[j]) && c != below[j] && (head_src[j] < 0 || src_is_above(head_src[j], c))) head_src[j] = c;
    if (bone_src[j] >= 0) head_src[j] = bone_src[j];
    if (head_src[j] < 0 || below[j] < 0 || below[j] == head_src[j] || !src_is_above(head_src[j], below[j])) continue;
    // Only chain bones are aligned: a bone out of a fork (the pelvis to a hip, the chest to a
    // clavicle) joins where the two skeletons place their joints differently by construction,
    // and turning it would move the joints below it.
    if (kids[std::size_t(J)].size() != 1 || src_kids[std::size_t(head_src[j])] != 1) continue;
    // So does the shoulder girdle's bone, from the clavicle to the shoulder: a skeleton found in
    // the shape runs it through the trunk's middle, an artist's from the sternum in front of it.
    // Turning it 23-30 degrees to an artist's rest direction moved the shoulder 60-90 mm back,
    // and the whole arm with it.
    if (is_girdle(arm.joints[std::size_t(J)].name)) continue;
    const Vec3 dt = rest_world(rest, arm.joints[j].node) - rest_world(rest, arm.joints[std::size_t(J)].node);
    const Vec3 ds = A * (src.rest[std::size_t(below[j])] - src.rest[std::size_t(head_src[j])]);
    if (dt.norm() < 1e-9 || ds.norm() < 1e-9) continue;
    align[j] = Quaterniond::FromTwoVectors(dt, ds);
  }
  // 4. Root motion, scaled by the hip heights.
  Vec3 up = Vec3::UnitZ();
  const int jp = arm.find("pelvis"), jh = arm.find("head");
  if (jp >= 0 && jh >= 0) up = (rest_world(rest, arm.joints[std::size_t(jh)].node) - rest_world(rest, arm.joints[std::size_t(jp)].node)).normalized();
  const int rig_root = 0;
  const Vec3 rig_root_at = rest_world(rest, arm.joints[std::size_t(rig_root)].node);
  // The lowest point of each: the rig's lowest joint, the clip's lowest joint or end site.
  double rig_low = 1e300;
  for (const Joint& jt : arm.joints) rig_low = std::min(rig_low, rest_world(rest, jt.node).dot(up));
  const Vec3 src_up = A.transpose() * up;
  const int s_root = src_of[std::size_t(rig_root)] >= 0 ? src_of[std::size_t(rig_root)] : 0;
  double src_low = 1e300;
  for (std::size_t s = 0; s < ns; ++s) {
    src_low = std::min(src_low, src.rest[s].dot(src_up));
    if (src.end_sites[s]) src_low = std::min(src_low, src.end_sites[s]->dot(src_up));
  }
  const double rig_h = rig_root_at.dot(up) - rig_low, src_h = src.rest[std::size_t(s_root)].dot(src_up) - src_low;
  out.root_scale = src_h > 1e-9 && rig_h > 0 ? rig_h / src_h : 1.0;
  // Frames.
  out.clip.fps = src.fps;
  std::vector<Quaterniond> W(nj);
  for (int f = 0; f < src.frames(); ++f) {
    const auto& G = src.global[std::size_t(f)];
    W[0] = src_of[0] >= 0 ? (qA * G[std::size_t(src_of[0])] * qA.conjugate()).normalized() : Quaterniond::Identity();
    for (std::size_t j = 1; j < nj; ++j) {
      const int J = arm.joints[j].parent;
      if (J < 0) {
        W[j] = Quaterniond::Identity();  // another piece's root
      } else if (head_src[j] >= 0) {
        W[j] = (qA * G[std::size_t(head_src[j])] * qA.conjugate() * align[j]).normalized();
      } else {
        W[j] = W[std::size_t(J)];
      }
    }
    std::vector<Quaterniond> local(nj);
    for (std::size_t j = 0; j < nj; ++j) {
      const int J = arm.joints[j].parent;
      local[j] = J < 0 ? W[j] : (W[std::size_t(J)].conjugate() * W[j]).normalized();
    }
    out.clip.local.push_back(std::move(local));
    out.clip.root.push_back(out.root_scale * (A * (src.root[std::size_t(f)] - src.root[0])));
  }
  return out;
}

}  // namespace voxrig
