#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <map>
#include <set>
#include <numbers>
#include <sstream>

#include "voxrig/core/atomic_file.hpp"
#include "voxrig/core/error.hpp"
#include "common.hpp"
#include "voxrig/interchange/bvh.hpp"

namespace voxrig {

using interchange::axes;
using interchange::joint_head;
using Eigen::Matrix3d;
using Eigen::Quaterniond;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

void check_exportable(const Rig& r) {
  for (std::size_t j = 1; j < r.armature.joints.size(); ++j)
    if (r.armature.joints[j].parent < 0)
      throw InvalidData("the tree is a forest (threshold culling): export needs a single tree");
}

// R = Rz(a) Rx(b) Ry(c), the middle angle in [-90, 90] degrees; the identity gives 0 0 0.
Vec3 euler_zxy(const Matrix3d& R) {
  const double sb = std::clamp(R(2, 1), -1.0, 1.0);
  const double b = std::asin(sb);
  double a, c;
  if (std::abs(sb) < 1 - 1e-12) {
    a = std::atan2(-R(0, 1), R(1, 1));
    c = std::atan2(-R(2, 0), R(2, 2));
  } else {  // gimbal lock: put everything into a
    a = std::atan2(R(1, 0), R(0, 0));
    c = 0;
  }
  return Vec3(a, b, c) / kDeg;
}

}  // namespace

namespace interchange {

RigTemplate template_of(const Armature& arm) {
  // Told apart by the joints only one template has: a humanoid's spine.1 and clavicles, a
  // quadruped's front toes (both have knees, elbows and a head.tip).
  const bool body = arm.find("pelvis") == 0 && arm.find("knee.L") >= 0 && arm.find("elbow.R") >= 0 &&
                    arm.find("head.tip") >= 0;
  if (body && arm.find("front_toe.L") >= 0) return RigTemplate::quadruped;
  if (body && arm.find("spine.1") >= 0 && arm.find("clavicle.L") >= 0) return RigTemplate::humanoid;
  return RigTemplate::none;
}

std::vector<std::string> bone_names(const Armature& arm, BoneNaming naming) {
  const RigTemplate kind = template_of(arm);
  const bool quadruped = kind == RigTemplate::quadruped, humanoid = kind == RigTemplate::humanoid;
  const std::map<std::string, std::string>& rigify = quadruped ? rigify_quadruped_segments() : rigify_segments();
  std::vector<std::string> out;
  if (naming == BoneNaming::mixamo) {
    if (!humanoid) throw InvalidArgument("--names mixamo names a humanoid template rig's bones (voxrig rig --template humanoid)");
    // Bone (by its tail joint) -> the Mixamo joint at its head.
    static const std::map<std::string, std::string> mixamo = [] {
      std::map<std::string, std::string> m{{"spine", "HipsSpine"}, {"spine.1", "Spine"}, {"chest", "Spine1"},
                                           {"neck", "Spine2"}, {"head", "Neck"}, {"head.tip", "Head"}};
      for (const auto& [side, S] : {std::pair<std::string, std::string>{"Left", ".L"}, {"Right", ".R"}}) {
        m["clavicle" + S] = side + "ShoulderRoot";
        m["shoulder" + S] = side + "Shoulder";
        m["elbow" + S] = side + "Arm";
        m["wrist" + S] = side + "ForeArm";
        m["hand" + S + ".tip"] = side + "Hand";
        m["hip" + S] = side + "HipRoot";
        m["knee" + S] = side + "UpLeg";
        m["ankle" + S] = side + "Leg";
        m["toe" + S] = side + "Foot";
        m["toe" + S + ".tip"] = side + "ToeBase";
        // Fingers: each phalanx after the Mixamo joint at its head; the palm's bone to a knuckle
        // (which Mixamo's skeleton lacks) after the finger, as LeftHandIndexRoot.
        for (const auto& [finger, name] : mixamo_fingers()) {
          m[name + S + ".1"] = side + "Hand" + finger + "Root";
          m[name + S + ".2"] = side + "Hand" + finger + "1";
          m[name + S + ".3"] = side + "Hand" + finger + "2";
          m[name + S + ".tip"] = side + "Hand" + finger + "3";
        }
      }
      return m;
    }();
    for (std::size_t j = 0; j < arm.joints.size(); ++j) {
      const auto it = mixamo.find(arm.joints[j].name);
      out.push_back("mixamorig:" + (j == 0 ? std::string("Hips") : it != mixamo.end() ? it->second : arm.joints[j].name));
    }
    return out;
  }
  for (std::size_t j = 0; j < arm.joints.size(); ++j) {
    const std::string& n = arm.joints[j].name;
    const auto it = rigify.find(n);
    out.push_back(!humanoid && !quadruped ? n : j == 0 ? std::string("root") : it != rigify.end() ? it->second : n);
  }
  return out;
}

std::optional<Rig> rig_named_by(const SkeletonTree& rest, const std::vector<std::string>& names,
                                const std::vector<int>& parents, std::vector<int>& index) {
  if (!rest.rig || names.empty() || names.size() != parents.size()) return std::nullopt;
  Rig r;
  r.tree = rest;
  r.armature = build_armature(rest, {});
  const Armature& arm = r.armature;
  if (arm.joints.size() != names.size()) return std::nullopt;
  std::vector<std::string> own;
  for (const Joint& j : arm.joints) own.push_back(j.name);
  for (const std::vector<std::string>& naming : {own, bone_names(arm, BoneNaming::rigify)}) {
    std::map<std::string, int> at;
    for (std::size_t j = 0; j < naming.size(); ++j) at.emplace(naming[j], int(j));
    if (at.size() != naming.size()) continue;
    index.assign(names.size(), -1);
    bool ok = true;
    for (std::size_t k = 0; k < names.size() && ok; ++k) {
      const auto it = at.find(names[k]);
      ok = it != at.end();
      if (ok) index[k] = it->second;
    }
    for (std::size_t k = 0; k < names.size() && ok; ++k) {
      const int want = arm.joints[std::size_t(index[k])].parent;
      ok = parents[k] < 0 ? want < 0 : want == index[std::size_t(parents[k])];
    }
    if (ok && std::set<int>(index.begin(), index.end()).size() == names.size()) return r;
  }
  index.clear();
  return std::nullopt;
}

}  // namespace interchange

void write_bvh(const std::filesystem::path& path, const Rig& r, const Clip& clip, BoneNaming naming) {
  check_exportable(r);
  const Armature& arm = r.armature;
  const std::vector<std::string> names = interchange::bone_names(arm, naming);
  const Matrix3d C = axes();
  const auto ch = arm.child_joints();
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(6);
  o << "HIERARCHY\n";
  std::vector<int> order;  // depth-first, the order of the MOTION columns
  auto emit = [&](auto&& self, int j, int depth) -> void {
    const std::string ind(std::size_t(depth) * 2, ' ');
    const Vec3 head = joint_head(r, j);
    const Vec3 off = C * (j == 0 ? head : Vec3(head - joint_head(r, arm.joints[std::size_t(j)].parent)));
    o << ind << (j == 0 ? "ROOT " : "JOINT ") << names[std::size_t(j)] << "\n" << ind << "{\n";
    o << ind << "  OFFSET " << off.x() << " " << off.y() << " " << off.z() << "\n";
    o << ind << "  CHANNELS " << (j == 0 ? "6 Xposition Yposition Zposition " : "3 ") << "Zrotation Xrotation Yrotation\n";
    order.push_back(j);
    for (int c : ch[std::size_t(j)]) self(self, c, depth + 1);
    if (ch[std::size_t(j)].empty()) {
      const Vec3 tail = C * Vec3(rest_world(r.tree, arm.joints[std::size_t(j)].node) - head);
      o << ind << "  End Site\n" << ind << "  {\n" << ind << "    OFFSET " << tail.x() << " " << tail.y() << " " << tail.z()
        << "\n" << ind << "  }\n";
    }
    o << ind << "}\n";
  };
  emit(emit, 0, 0);
  o << "MOTION\nFrames: " << clip.frames() << "\nFrame Time: " << std::setprecision(8) << 1.0 / clip.fps << "\n";
  o.precision(10);  // degrees: re-imported poses match to ~1e-10 degree
  const Vec3 root0 = rest_world(r.tree, arm.joints[0].node);
  for (int f = 0; f < clip.frames(); ++f) {
    bool first = true;
    for (int j : order) {
      if (j == 0) {
        const Vec3 p = C * (root0 + clip.root[std::size_t(f)]);
        o << p.x() << " " << p.y() << " " << p.z();
        first = false;
      }
      const Matrix3d R = C * clip.local[std::size_t(f)][std::size_t(j)].toRotationMatrix() * C.transpose();
      const Vec3 e = euler_zxy(R);
      o << (first ? "" : " ") << e[0] << " " << e[1] << " " << e[2];
      first = false;
    }
    o << "\n";
  }
  write_text_file(path, o.str());
}

namespace {

struct BvhJoint {
  std::string name;
  int parent = -1;
  Vec3 offset = Vec3::Zero();
  std::vector<std::string> channels;
};

class Tokens {
 public:
  Tokens(const std::string& text, std::string src) : src_(std::move(src)) {
    int line = 1;
    std::string cur;
    for (char c : text) {
      if (c == '\n' || c == ' ' || c == '\t' || c == '\r') {
        if (!cur.empty()) tok_.push_back({cur, line}), cur.clear();
        if (c == '\n') ++line;
      } else {
        cur += c;
      }
    }
    if (!cur.empty()) tok_.push_back({cur, line});
  }
  bool done() const { return i_ >= tok_.size(); }
  const std::string& peek() const {
    if (done()) fail("unexpected end of file");
    return tok_[i_].first;
  }
  std::string next() {
    const std::string& s = peek();
    ++i_;
    return s;
  }
  void expect(const std::string& s) {
    if (next() != s) fail("expected '" + s + "'", -1);
  }
  double number() {
    const std::string s = next();
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    if (end == s.c_str() || *end != '\0' || !std::isfinite(v)) fail("expected a number, got '" + s + "'", -1);
    return v;
  }
  [[noreturn]] void fail(const std::string& what, int back = 0) const {
    const std::size_t k = std::min(tok_.size() - (tok_.empty() ? 0 : 1), std::size_t(std::max<long>(0, long(i_) + back)));
    const int line = tok_.empty() ? 1 : tok_[k].second;
    throw InvalidData(src_ + ": line " + std::to_string(line) + ": " + what);
  }

 private:
  std::string src_;
  std::vector<std::pair<std::string, int>> tok_;
  std::size_t i_ = 0;
};

// Reads one joint's header (name, OFFSET, CHANNELS) after ROOT or JOINT.
BvhJoint joint_header(Tokens& t, int parent) {
  BvhJoint j;
  j.name = t.next();
  j.parent = parent;
  t.expect("{");
  t.expect("OFFSET");
  const double ox = t.number(), oy = t.number(), oz = t.number();  // in file order
  j.offset = Vec3(ox, oy, oz);
  t.expect("CHANNELS");
  const double n = t.number();
  if (n != 3 && n != 6) t.fail("a joint has 3 or 6 channels", -1);
  for (int i = 0; i < int(n); ++i) {
    const std::string c = t.next();
    if (c != "Xposition" && c != "Yposition" && c != "Zposition" && c != "Xrotation" && c != "Yrotation" && c != "Zrotation")
      t.fail("unknown channel '" + c + "'", -1);
    j.channels.push_back(c);
  }
  return j;
}

// The joint hierarchy after ROOT, depth first. Iterative, with the open joints on an explicit
// stack: a file nested a million joints deep is read (or refused) without deep recursion.
void parse_hierarchy(Tokens& t, std::vector<BvhJoint>& out, std::vector<std::pair<int, Vec3>>* ends = nullptr) {
  std::vector<int> open;
  out.push_back(joint_header(t, -1));
  open.push_back(0);
  while (!open.empty()) {
    const std::string k = t.next();
    if (k == "}") {
      open.pop_back();
    } else if (k == "JOINT") {
      out.push_back(joint_header(t, open.back()));
      open.push_back(int(out.size()) - 1);
    } else if (k == "End") {
      t.expect("Site");
      t.expect("{");
      t.expect("OFFSET");
      const double ex = t.number(), ey = t.number(), ez = t.number();
      if (ends) ends->push_back({open.back(), Vec3(ex, ey, ez)});
      t.expect("}");
    } else {
      t.fail("expected JOINT, End Site or '}', got '" + k + "'", -1);
    }
  }
}

// One joint's channels of a frame, in file order: its rotation (R = the channels' rotations in
// their order) and its position (the offset, with any position channels in place).
void read_channels(Tokens& t, const BvhJoint& j, Matrix3d& R, Vec3& pos) {
  R = Matrix3d::Identity();
  pos = j.offset;
  for (const std::string& c : j.channels) {
    const double v = t.number();
    const Vec3 ax = c[0] == 'X' ? Vec3::UnitX() : c[0] == 'Y' ? Vec3::UnitY() : Vec3::UnitZ();
    if (c[1] == 'r') R = R * Eigen::AngleAxisd(v * kDeg, ax).toRotationMatrix();
    else pos[c[0] - 'X'] = v;
  }
}

// A BVH file's text, its hierarchy (joints, end sites) and its frame count and time; the tokens
// are left at the first frame's values.
struct BvhFile {
  std::string src;
  Tokens t;
  std::vector<BvhJoint> js;
  std::vector<std::pair<int, Vec3>> ends;  // joint, end site offset
  double nf = 0, ft = 0;

  static std::string text(const std::filesystem::path& path) {
    protect_input(path);
    std::ifstream f(path, std::ios::binary);
    if (!f) throw IoError("cannot open '" + path.string() + "'");
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
  }
  explicit BvhFile(const std::filesystem::path& path) : src(path.string()), t(text(path), path.string()) {
    t.expect("HIERARCHY");
    t.expect("ROOT");
    parse_hierarchy(t, js, &ends);
    t.expect("MOTION");
    t.expect("Frames:");
    nf = t.number();
    if (nf < 1 || nf > 100000 || nf != std::floor(nf)) t.fail("bad frame count", -1);
    t.expect("Frame");
    t.expect("Time:");
    ft = t.number();
    if (!(ft > 0)) t.fail("frame time must be > 0", -1);
  }
};

}  // namespace

ImportedClip read_bvh(const std::filesystem::path& path, const SkeletonTree& rest) {
  BvhFile file(path);
  const std::string& src = file.src;
  Tokens& t = file.t;
  const std::vector<BvhJoint>& js = file.js;
  const double nf = file.nf, ft = file.ft;

  // Rebuild the armature the names describe and check it against the tree.
  std::vector<std::string> names;
  std::vector<int> parents;
  for (const auto& j : js) names.push_back(j.name), parents.push_back(j.parent);
  ImportedClip out;
  out.rig = rig_for_joint_names(rest, names, parents, src);
  const Armature& arm = out.rig.armature;
  const Matrix3d C = axes();
  std::vector<int> to_arm(js.size());
  for (std::size_t i = 0; i < js.size(); ++i) to_arm[i] = arm.find(js[i].name);
  // Offsets must match the tree's geometry.
  for (std::size_t i = 0; i < js.size(); ++i) {
    const int j = to_arm[i];
    const Vec3 head = joint_head(out.rig, j);
    const Vec3 want = C * (i == 0 ? head : Vec3(head - joint_head(out.rig, arm.joints[std::size_t(j)].parent)));
    if ((want - js[i].offset).norm() > 1e-3 * std::max(1.0, want.norm()) + 1e-3)
      throw InvalidData(src + ": made for a different armature: joint '" + js[i].name + "' is offset differently");
  }
  out.clip.fps = 1.0 / ft;
  const Vec3 root0 = rest_world(rest, arm.joints[0].node);
  for (int fr = 0; fr < int(nf); ++fr) {
    std::vector<Quaterniond> local(arm.joints.size(), Quaterniond::Identity());
    Vec3 root_t = Vec3::Zero();
    for (std::size_t i = 0; i < js.size(); ++i) {
      Matrix3d R;
      Vec3 pos;
      read_channels(t, js[i], R, pos);
      if (i == 0) {
        root_t = C.transpose() * pos - root0;
      } else if ((pos - js[i].offset).norm() > 1e-3 * std::max(1.0, pos.norm()) + 1e-3) {
        t.fail("joint '" + js[i].name + "' is translated: voxrig limbs only rotate about their joints", -1);
      }
      local[std::size_t(to_arm[i])] = Quaterniond(C.transpose() * R * C).normalized();
    }
    out.clip.local.push_back(std::move(local));
    out.clip.root.push_back(root_t);
  }
  if (!t.done()) t.fail("more values than " + std::to_string(int(nf)) + " frames hold");
  return out;
}

SourceClip read_bvh_clip(const std::filesystem::path& path) {
  BvhFile file(path);
  const std::string& src = file.src;
  Tokens& t = file.t;
  const std::vector<BvhJoint>& js = file.js;
  const auto& ends = file.ends;
  const double nf = file.nf, ft = file.ft;
  const Matrix3d C = axes();
  SourceClip out;
  out.source = src;
  out.fps = 1.0 / ft;
  const std::size_t n = js.size();
  for (const BvhJoint& j : js) out.names.push_back(j.name), out.parents.push_back(j.parent);
  // Rest: every rotation zero, joints at their offsets (world axes, the file's unit).
  out.rest.resize(n);
  for (std::size_t i = 0; i < n; ++i)
    out.rest[i] = C.transpose() * js[i].offset + (js[i].parent < 0 ? Vec3::Zero() : out.rest[std::size_t(js[i].parent)]);
  out.end_sites.assign(n, std::nullopt);
  for (const auto& [j, off] : ends) out.end_sites[std::size_t(j)] = out.rest[std::size_t(j)] + C.transpose() * off;
  for (int fr = 0; fr < int(nf); ++fr) {
    std::vector<Quaterniond> global(n, Quaterniond::Identity());
    std::vector<Vec3> pos(n, Vec3::Zero());
    for (std::size_t i = 0; i < n; ++i) {
      Matrix3d R;
      Vec3 p;
      read_channels(t, js[i], R, p);
      const Quaterniond local(C.transpose() * R * C);
      const int par = js[i].parent;
      global[i] = par < 0 ? local.normalized() : (global[std::size_t(par)] * local).normalized();
      pos[i] = par < 0 ? Vec3(C.transpose() * p) : Vec3(pos[std::size_t(par)] + global[std::size_t(par)] * (C.transpose() * p));
    }
    out.global.push_back(std::move(global));
    out.root.push_back(pos[0]);
  }
  if (!t.done()) t.fail("more values than " + std::to_string(int(nf)) + " frames hold");
  return out;
}

}  // namespace voxrig
