#include "voxrig/pose/pose.hpp"

#include <algorithm>
#include <charconv>
#include <cstring>
#include <cmath>
#include <numbers>
#include <set>

#include "../core/json_util.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/core/memory.hpp"
#include "voxrig/regrow/reconstruct.hpp"

namespace voxrig {

using namespace json_util;
using Eigen::Quaterniond;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

Vec3 vec3(const json& v, const std::string& src, const std::string& where) {
  const auto a = numbers<3>(v, src, where);
  return Vec3(a[0], a[1], a[2]);
}

NodeRef parse_ref(const json& v, const std::string& src, const std::string& where) {
  if (v.is_string()) return {v.get<std::string>(), src + ": " + where, std::nullopt};
  if (v.is_number_integer()) return {int(v.get<long long>()), src + ": " + where, std::nullopt};
  if (v.is_object() && v.size() == 1 && v.contains("at"))
    return {std::string(), src + ": " + where + ".at", vec3(v["at"], src, where + ".at")};
  bad(src, where, "expected a joint name, a node id or {\"at\": [x, y, z]} (world mm)");
}

// "joint", or "at": [x, y, z] in its place (world mm).
NodeRef parse_ref_or_at(const json& e, const char* key, const std::string& src, const std::string& w) {
  const json* k = optional_field(e, key);
  const json* at = optional_field(e, "at");
  if (k && at) bad(src, w, std::string("give either \"") + key + "\" or \"at\", not both");
  if (at) return {std::string(), src + ": " + w + ".at", vec3(*at, src, w + ".at")};
  return parse_ref(field(e, key, src, w), src, w + "." + key);
}

}  // namespace

Quaterniond parse_rotation(const json& j, const std::string& src, const std::string& where) {
  int forms = 0;
  Quaterniond q = Quaterniond::Identity();
  if (const json* axis = optional_field(j, "axis")) {
    ++forms;
    const Vec3 a = vec3(*axis, src, join(where, "axis"));
    if (a.norm() < 1e-12) bad(src, join(where, "axis"), "a rotation axis cannot be zero");
    const double angle = number(field(j, "angle", src, where), src, join(where, "angle"));
    q = Quaterniond(Eigen::AngleAxisd(angle * kDeg, a.normalized()));
  }
  if (const json* qu = optional_field(j, "quaternion")) {
    ++forms;
    const auto w = numbers<4>(*qu, src, join(where, "quaternion"));
    q = Quaterniond(w[0], w[1], w[2], w[3]);
    if (q.norm() < 1e-12) bad(src, join(where, "quaternion"), "a zero quaternion is no rotation");
    q.normalize();
  }
  if (const json* eu = optional_field(j, "euler")) {
    ++forms;
    const auto e = numbers<3>(*eu, src, join(where, "euler"));
    const json& ord = field(j, "order", src, where);
    if (!ord.is_string()) bad(src, join(where, "order"), "expected an axis order such as \"XYZ\"");
    std::string o = ord.get<std::string>();
    for (auto& c : o) c = char(std::toupper(static_cast<unsigned char>(c)));
    if (o.size() != 3 || std::set<char>(o.begin(), o.end()) != std::set<char>{'X', 'Y', 'Z'})
      bad(src, join(where, "order"), std::string("'").append(ord.get<std::string>()).append("' is not an order of X, Y and Z"));
    q = Quaterniond::Identity();
    for (int i = 0; i < 3; ++i) {
      const Vec3 ax = o[std::size_t(i)] == 'X' ? Vec3::UnitX() : o[std::size_t(i)] == 'Y' ? Vec3::UnitY() : Vec3::UnitZ();
      q = q * Quaterniond(Eigen::AngleAxisd(e[std::size_t(i)] * kDeg, ax));
    }
  }
  if (forms != 1)
    bad(src, where.empty() ? "rotation" : where,
        forms == 0 ? "give the rotation as axis+angle, quaternion or euler+order"
                   : "give only one of axis+angle, quaternion, euler");
  return q;
}

Pose parse_pose(const json& j, const std::string& src, const std::filesystem::path& base_dir) {
  Pose p;
  if (!j.is_object()) bad(src, "top level", "expected a JSON object");
  if (const json* f = optional_field(j, "format"))
    if (!f->is_string() || f->get<std::string>() != "voxrig-pose")
      bad(src, "format", "not a voxrig pose (expected \"voxrig-pose\")");
  if (const json* r = optional_field(j, "rotations")) {
    if (!r->is_array()) bad(src, "rotations", "expected an array");
    for (std::size_t i = 0; i < r->size(); ++i) {
      const std::string w = "rotations[" + std::to_string(i) + "]";
      const json& e = (*r)[i];
      LimbRotation lr;
      if (!e.is_object()) bad(src, w, "expected an object");
      const json* plane = optional_field(e, "plane");
      const json* label = optional_field(e, "label");
      if (int(plane != nullptr) + int(label != nullptr) + int(e.contains("joint") || e.contains("at")) != 1)
        bad(src, w, "name the limb once: a \"joint\" (or \"at\"), a \"plane\" or a \"label\"");
      if (plane) {
        if (!plane->is_object()) bad(src, w + ".plane", "expected {\"point\": [x, y, z], \"normal\": [x, y, z]}");
        PlaneLimb pl;
        pl.point = vec3(field(*plane, "point", src, w + ".plane"), src, w + ".plane.point");
        pl.normal = vec3(field(*plane, "normal", src, w + ".plane"), src, w + ".plane.normal");
        if (!(pl.normal.norm() > 1e-12)) bad(src, w + ".plane.normal", "a plane's normal cannot be zero");
        pl.normal.normalize();
        lr.plane = pl;
        lr.joint = {std::string(), src + ": " + w + ".plane", std::nullopt};
      } else if (label) {
        LabelLimb ll;
        ll.label = number(*label, src, w + ".label");
        const json& files = field(e, "labels", src, w);
        if (!files.is_string() || files.get<std::string>().empty())
          bad(src, w + ".labels", "expected the label map's file name");
        ll.labels = std::filesystem::path(files.get<std::string>());
        if (ll.labels.is_relative() && !base_dir.empty()) ll.labels = base_dir / ll.labels;
        lr.label = ll;
        lr.joint = {std::string(), src + ": " + w + ".label", std::nullopt};
      } else {
        lr.joint = parse_ref_or_at(e, "joint", src, w);
        if (const json* c = optional_field(e, "child")) lr.child = parse_ref(*c, src, w + ".child");
      }
      lr.rotation = parse_rotation(e, src, w);
      p.rotations.push_back(lr);
    }
  }
  if (const json* t = optional_field(j, "root_translation")) p.root_translation = vec3(*t, src, "root_translation");
  if (const json* e = optional_field(j, "edits")) {
    if (!e->is_array()) bad(src, "edits", "expected an array");
    for (std::size_t i = 0; i < e->size(); ++i) {
      const std::string w = "edits[" + std::to_string(i) + "]";
      const json& x = (*e)[i];
      const json& ty = field(x, "type", src, w);
      if (!ty.is_string()) bad(src, w + ".type", "expected a string");
      const std::string type = ty.get<std::string>();
      RadiusEdit r;
      if (type == "scale" || type == "bulge" || type == "pinch") {
        r.type = type == "bulge" ? RadiusEdit::Type::bulge : type == "pinch" ? RadiusEdit::Type::pinch : RadiusEdit::Type::scale;
        r.node = parse_ref_or_at(x, "node", src, w);
        r.factor = number(field(x, "factor", src, w), src, w + ".factor");
        if (r.factor <= 0) bad(src, w + ".factor", "must be > 0");
        if (r.type == RadiusEdit::Type::bulge && r.factor < 1) bad(src, w + ".factor", "a bulge grows: factor >= 1");
        if (r.type == RadiusEdit::Type::pinch && r.factor > 1) bad(src, w + ".factor", "a pinch shrinks: factor <= 1");
        if (const json* f = optional_field(x, "falloff")) r.falloff = number(*f, src, w + ".falloff");
        if (r.falloff < 0) bad(src, w + ".falloff", "must be >= 0 (mm)");
      } else if (type == "ripple") {
        r.type = RadiusEdit::Type::ripple;
        r.node = parse_ref(field(x, "from", src, w), src, w + ".from");
        r.to = parse_ref(field(x, "to", src, w), src, w + ".to");
        r.amplitude = number(field(x, "amplitude", src, w), src, w + ".amplitude");
        if (!(r.amplitude > -1 && r.amplitude < 1)) bad(src, w + ".amplitude", "must be in (-1, 1)");
        r.wavelength = number(field(x, "wavelength", src, w), src, w + ".wavelength");
        if (r.wavelength <= 0) bad(src, w + ".wavelength", "must be > 0 (mm)");
        if (const json* ph = optional_field(x, "phase")) r.phase = number(*ph, src, w + ".phase");
      } else if (type == "add_limb") {
        r.type = RadiusEdit::Type::add_limb;
        r.node = parse_ref(field(x, "from", src, w), src, w + ".from");
        r.target = vec3(field(x, "to", src, w), src, w + ".to");
        if (const json* tr = optional_field(x, "tip_radius")) {
          r.tip_radius = number(*tr, src, w + ".tip_radius");
          if (r.tip_radius <= 0) bad(src, w + ".tip_radius", "must be > 0");
        }
        if (const json* st = optional_field(x, "step")) {
          r.step = number(*st, src, w + ".step");
          if (r.step < 0.1 || r.step > 100) bad(src, w + ".step", "must be in [0.1, 100] voxels");
        }
      } else {
        bad(src, w + ".type", "unknown edit '" + type + "' (use scale, bulge, pinch, ripple, add_limb)");
      }
      p.edits.push_back(r);
    }
  }
  if (const json* ik = optional_field(j, "ik")) {
    if (!ik->is_array()) bad(src, "ik", "expected an array");
    for (std::size_t i = 0; i < ik->size(); ++i) {
      const std::string w = "ik[" + std::to_string(i) + "]";
      const json& x = (*ik)[i];
      IkGoal g;
      g.end = parse_ref_or_at(x, "end", src, w);
      if (const json* c = optional_field(x, "chain")) {
        const long long n = integer(*c, src, w + ".chain");
        if (n < 1 || n > 64) bad(src, w + ".chain", "must be 1..64 bones");
        g.chain = int(n);
      }
      g.target = vec3(field(x, "target", src, w), src, w + ".target");
      p.ik.push_back(g);
    }
  }
  for (const auto& [k, v] : j.items())
    if (k != "format" && k != "version" && k != "rotations" && k != "root_translation" && k != "edits" && k != "ik" &&
        k != "comment")
      bad(src, k, "unknown field (a pose has rotations, root_translation, edits, ik)");
  return p;
}

Pose read_pose(const std::filesystem::path& path) {
  return parse_pose(parse_file(path.string()), path.string(), path.parent_path());
}

std::optional<int> joint_name_node(const std::string& name) {
  for (const char* kind : {"root_", "end_", "bend_", "branch_"}) {
    if (name.rfind(kind, 0) != 0) continue;
    const std::string digits = name.substr(std::strlen(kind));
    int id = -1;
    const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), id);
    if (ec == std::errc() && end == digits.data() + digits.size() && !digits.empty() && id >= 0) return id;
  }
  return std::nullopt;
}

int resolve_node(const NodeRef& r, const SkeletonTree& t, const Armature* arm) {
  auto in_tree = [&](int id) {
    if (id < 0 || id >= int(t.nodes.size()))
      throw InvalidData(r.where + ": node " + std::to_string(id) + " is not a node of the tree (0.." +
                        std::to_string(t.nodes.size() - 1) + ")");
    return id;
  };
  if (r.at) throw InvalidData(r.where + ": a joint given by \"at\" must be resolved first (resolve_places)");
  if (const int* id = std::get_if<int>(&r.ref)) return in_tree(*id);
  const std::string& name = std::get<std::string>(r.ref);
  if (arm) {
    const int j = arm->find(name);
    if (j >= 0) return arm->joints[std::size_t(j)].node;
  } else if (t.rig) {  // a rig names its joints itself (radius edits resolve without an armature)
    for (const RigJoint& rj : t.rig->joints)
      if (rj.name == name) return rj.node;
  }
  if (!arm && name == "root") {
    for (std::size_t i = 0; i < t.nodes.size(); ++i)
      if (t.nodes[i].parent < 0) return int(i);
  }
  // A name 'voxrig joints' listed carries its node (the armature here may name it differently
  // when other joints were added); with an armature, that node must be one of its joints.
  if (const auto id = joint_name_node(name); id && *id < int(t.nodes.size()) && (!arm || arm->joint_of_node(*id) >= 0))
    return *id;
  throw InvalidData(r.where + ": unknown joint '" + name + "' (list them with 'voxrig joints TREE.json')");
}

int resolve_edit_node(const NodeRef& r, const SkeletonTree& t) { return resolve_node(r, t, nullptr); }

std::vector<int> referenced_joint_nodes(const Pose& p) {
  std::vector<int> out;
  auto add = [&](const NodeRef& r) {
    if (const int* id = std::get_if<int>(&r.ref)) out.push_back(*id);
    else if (const auto named = joint_name_node(std::get<std::string>(r.ref))) out.push_back(*named);
  };
  for (const auto& r : p.rotations) {
    add(r.joint);
    if (r.child && std::holds_alternative<std::string>(r.child->ref)) add(*r.child);
  }
  for (const auto& g : p.ik) add(g.end);
  return out;
}

SkeletonTree with_new_limbs(const SkeletonTree& rest, const std::vector<RadiusEdit>& edits) {
  SkeletonTree t = rest;
  const Geometry& g = t.grid;
  const double unit_mm = t.metric.unit_mm(g);
  const double diag_mm = Vec3(g.dims[0] * g.spacing[0], g.dims[1] * g.spacing[1], g.dims[2] * g.spacing[2]).norm();
  std::uint64_t new_nodes = 0;
  for (const RadiusEdit& e : edits) {
    if (e.type != RadiusEdit::Type::add_limb) continue;
    const int from = resolve_edit_node(e.node, t);
    const Vec3 a = t.nodes[std::size_t(from)].position, b = e.target;
    if (!b.allFinite()) throw InvalidData(e.node.where + ": the new limb's tip is not finite");
    // The tip must lie in the grid (index space, within half a voxel of its edge): a limb that
    // leaves it is never regrown there, and a far tip made millions of nodes.
    for (int ax = 0; ax < 3; ++ax)
      if (!(b[ax] >= -0.5 && b[ax] <= g.dims[std::size_t(ax)] - 0.5))
        throw InvalidData(e.node.where + ": the new limb's tip (" + std::to_string(b.x()) + ", " + std::to_string(b.y()) +
                          ", " + std::to_string(b.z()) + ") lies outside the " + std::to_string(g.dims[0]) + "x" +
                          std::to_string(g.dims[1]) + "x" + std::to_string(g.dims[2]) + " grid (index space)");
    const double r0 = t.nodes[std::size_t(from)].dt, r1 = e.tip_radius > 0 ? e.tip_radius : 0.5 * r0;
    if (r1 * unit_mm > diag_mm)
      throw InvalidData(e.node.where + ": tip_radius " + std::to_string(r1) + " is larger than the whole grid");
    const int steps = std::max(1, int(std::ceil((b - a).norm() / e.step)));
    new_nodes += std::uint64_t(steps);
    check_memory(checked_mul(t.nodes.size() + new_nodes, sizeof(TreeNode), "add_limb"),
                 "the tree with " + std::to_string(new_nodes) + " new limb nodes");
    int parent = from;
    for (int s = 1; s <= steps; ++s) {
      const double f = double(s) / steps;
      TreeNode n;
      n.position = a + f * (b - a);
      for (int ax = 0; ax < 3; ++ax)
        n.voxel[std::size_t(ax)] = std::clamp(int(std::lround(n.position[ax])), 0, t.grid.dims[std::size_t(ax)] - 1);
      n.dt = r0 + f * (r1 - r0);
      n.parent = parent;
      t.nodes.push_back(n);
      parent = int(t.nodes.size()) - 1;
    }
  }
  return t;
}

std::vector<double> edited_radii(const SkeletonTree& t, const std::vector<RadiusEdit>& edits) {
  std::vector<double> dt(t.nodes.size());
  for (std::size_t i = 0; i < dt.size(); ++i) dt[i] = t.nodes[i].dt;
  for (const RadiusEdit& e : edits) {
    if (e.type == RadiusEdit::Type::add_limb) continue;
    const int c = resolve_edit_node(e.node, t);
    if (e.type == RadiusEdit::Type::ripple) {
      const int to = resolve_edit_node(*e.to, t);
      // Tree path from c to `to` through their lowest common ancestor.
      std::vector<int> up_a{c}, up_b{to};
      while (t.nodes[std::size_t(up_a.back())].parent >= 0) up_a.push_back(t.nodes[std::size_t(up_a.back())].parent);
      while (t.nodes[std::size_t(up_b.back())].parent >= 0) up_b.push_back(t.nodes[std::size_t(up_b.back())].parent);
      if (up_a.back() != up_b.back()) throw InvalidData(e.node.where + ": the ripple's ends lie in different components");
      while (up_a.size() > 1 && up_b.size() > 1 && up_a[up_a.size() - 2] == up_b[up_b.size() - 2]) up_a.pop_back(), up_b.pop_back();
      std::vector<int> path = up_a;
      for (std::size_t i = up_b.size() - 1; i-- > 0;) path.push_back(up_b[i]);
      double s = 0;
      for (std::size_t i = 0; i < path.size(); ++i) {
        if (i > 0) s += (rest_world(t, path[i]) - rest_world(t, path[i - 1])).norm();
        dt[std::size_t(path[i])] *= 1.0 + e.amplitude * std::sin(2 * std::numbers::pi * s / e.wavelength + e.phase * kDeg);
      }
      continue;
    }
    const Vec3 pc = rest_world(t, c);
    for (std::size_t i = 0; i < dt.size(); ++i) {
      double w;
      if (e.falloff <= 0) {
        w = int(i) == c ? 1.0 : 0.0;
      } else {
        const double d = (rest_world(t, int(i)) - pc).norm() / e.falloff;
        w = d >= 1 ? 0.0 : (1 - d * d) * (1 - d * d);
      }
      dt[i] *= 1.0 + (e.factor - 1.0) * w;
    }
  }
  return dt;
}

namespace {

// Joints in the subtree of joint j (j included).
std::vector<int> joint_subtree(const Armature& arm, int j) {
  const auto ch = arm.child_joints();
  std::vector<int> out{j};
  for (std::size_t h = 0; h < out.size(); ++h)
    for (int c : ch[std::size_t(out[h])]) out.push_back(c);
  return out;
}

Vec3 joint_world(const SkeletonTree& t, const Armature& arm, const BoneTransforms& T, int j) {
  return T[std::size_t(j)] * rest_world(t, arm.joints[std::size_t(j)].node);
}

bool free_joint(const JointLimits& l) { return l.cone >= 180 && l.twist_min <= -180 && l.twist_max >= 180; }

void clamp_joint(const SkeletonTree& t, const Armature& arm, BonePose& bp, int j) {
  const Joint& jt = arm.joints[std::size_t(j)];
  if (jt.parent < 0 || free_joint(jt.limits)) return;
  const Vec3 axis = rest_world(t, jt.node) - rest_world(t, arm.joints[std::size_t(jt.parent)].node);
  bp.local[std::size_t(j)] = clamp_to_limits(bp.local[std::size_t(j)], axis, jt.limits);
}

// FABRIK on the chain's joint positions, then bone rotations that realise them.
void solve_ik(const SkeletonTree& t, const Armature& arm, BonePose& bp, const IkGoal& g) {
  const int end_node = resolve_node(g.end, t, &arm);
  const int end = arm.joint_of_node(end_node);
  if (end < 0) throw InvalidData(g.end.where + ": node " + std::to_string(end_node) + " is not a joint");
  std::vector<int> chain{end};  // end ... top
  while (int(chain.size()) <= g.chain && arm.joints[std::size_t(chain.back())].parent >= 0)
    chain.push_back(arm.joints[std::size_t(chain.back())].parent);
  if (chain.size() < 2) throw InvalidData(g.end.where + ": the root cannot be moved by IK");
  std::reverse(chain.begin(), chain.end());  // top ... end
  BoneTransforms T = forward_kinematics(t, arm, bp.local, bp.root_translation);
  std::vector<Vec3> P;
  for (int j : chain) P.push_back(joint_world(t, arm, T, j));
  std::vector<double> len;
  for (std::size_t i = 0; i + 1 < P.size(); ++i) len.push_back((P[i + 1] - P[i]).norm());
  const Vec3 base = P.front();
  double total = 0;
  for (double l : len) total += l;
  if ((g.target - base).norm() >= total) {  // out of reach: stretch towards the target
    const Vec3 dir = (g.target - base).normalized();
    for (std::size_t i = 1; i < P.size(); ++i) P[i] = P[i - 1] + dir * len[i - 1];
  } else {
    for (int it = 0; it < g.iterations; ++it) {
      P.back() = g.target;
      for (std::size_t i = P.size() - 1; i-- > 0;) P[i] = P[i + 1] + (P[i] - P[i + 1]).normalized() * len[i];
      P.front() = base;
      for (std::size_t i = 1; i < P.size(); ++i) P[i] = P[i - 1] + (P[i] - P[i - 1]).normalized() * len[i - 1];
      if ((P.back() - g.target).norm() < 1e-6) break;
    }
  }
  // Turn each bone from its current direction to the solved one, top down.
  for (std::size_t i = 0; i + 1 < chain.size(); ++i) {
    const int bone = chain[i + 1];
    const Vec3 head = joint_world(t, arm, T, chain[i]);
    const Vec3 cur = joint_world(t, arm, T, bone) - head, want = P[i + 1] - head;
    if (cur.norm() < 1e-12 || want.norm() < 1e-12) continue;
    const Quaterniond d = Quaterniond::FromTwoVectors(cur, want);
    Eigen::Isometry3d R = Eigen::Isometry3d::Identity();
    R.translate(head);
    R.rotate(d);
    R.translate(-head);
    for (int j : joint_subtree(arm, bone)) T[std::size_t(j)] = R * T[std::size_t(j)];
  }
  local_from_transforms(t, arm, T, bp.local, bp.root_translation);
  // Limits: clamp the chain's bones, then cyclic coordinate descent within them.
  bool limited = false;
  for (std::size_t i = 1; i < chain.size(); ++i) limited = limited || !free_joint(arm.joints[std::size_t(chain[i])].limits);
  if (!limited) return;
  for (std::size_t i = 1; i < chain.size(); ++i) clamp_joint(t, arm, bp, chain[i]);
  for (int it = 0; it < 24; ++it) {
    for (std::size_t i = chain.size(); i-- > 1;) {  // from the end's bone up to the top's
      const int bone = chain[i], head = arm.joints[std::size_t(bone)].parent;
      T = forward_kinematics(t, arm, bp.local, bp.root_translation);
      const Vec3 H = joint_world(t, arm, T, head), E = joint_world(t, arm, T, chain.back());
      if ((E - H).norm() > 1e-9 && (g.target - H).norm() > 1e-9) {
        const Quaterniond d = Quaterniond::FromTwoVectors(E - H, g.target - H);
        const Quaterniond Rh(T[std::size_t(head)].rotation());
        bp.local[std::size_t(bone)] = ((Rh.conjugate() * d * Rh) * bp.local[std::size_t(bone)]).normalized();
        clamp_joint(t, arm, bp, bone);
      }
    }
    T = forward_kinematics(t, arm, bp.local, bp.root_translation);
    if ((joint_world(t, arm, T, chain.back()) - g.target).norm() < 1e-6) break;
  }
}

}  // namespace

Quaterniond clamp_to_limits(const Quaterniond& q0, const Vec3& bone, const JointLimits& lim) {
  if (bone.norm() < 1e-12) return q0;
  const Vec3 a = bone.normalized();
  Quaterniond q = q0.normalized();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  // Swing-twist: q = swing * twist, twist about the bone's rest direction.
  const double p = q.vec().dot(a);
  Quaterniond twist(q.w(), p * a.x(), p * a.y(), p * a.z());
  if (twist.norm() < 1e-12) twist = Quaterniond::Identity();
  twist.normalize();
  Quaterniond swing = (q * twist.conjugate()).normalized();
  double tw = 2 * std::atan2(twist.vec().dot(a), twist.w()) / kDeg;  // degrees
  if (tw > 180) tw -= 360;
  if (tw < -180) tw += 360;
  const double tc = std::clamp(tw, lim.twist_min, lim.twist_max);
  if (tc != tw) twist = Quaterniond(Eigen::AngleAxisd(tc * kDeg, a));
  if (swing.w() < 0) swing.coeffs() = -swing.coeffs();
  const double sw = 2 * std::acos(std::clamp(swing.w(), -1.0, 1.0)) / kDeg;
  if (sw > lim.cone && sw > 1e-12) swing = Quaterniond::Identity().slerp(lim.cone / sw, swing);
  return (swing * twist).normalized();
}

BonePose resolve_pose(const Pose& p, const SkeletonTree& t, const Armature& arm) {
  BonePose bp;
  bp.local.assign(arm.joints.size(), Quaterniond::Identity());
  bp.root_translation = p.root_translation;
  const auto adj = t.adjacency();
  const auto ch = arm.child_joints();
  for (const LimbRotation& r : p.rotations) {
    const int jn = resolve_node(r.joint, t, &arm);
    const int j = arm.joint_of_node(jn);
    if (j < 0)
      throw InvalidData(r.joint.where + ": node " + std::to_string(jn) + " is not a joint of the armature");
    std::vector<int> bones;
    if (!r.child) {
      if (j == 0 || arm.joints[std::size_t(j)].parent < 0) {
        bones.push_back(j);  // a root turns its whole component
      } else {
        bones = ch[std::size_t(j)];
        if (bones.empty())
          throw InvalidData(r.joint.where + ": joint '" + arm.joints[std::size_t(j)].name + "' is an end: nothing hangs below it");
      }
    } else if (const int* id = std::get_if<int>(&r.child->ref)) {
      if (*id < 0 || *id >= int(t.nodes.size()))
        throw InvalidData(r.child->where + ": node " + std::to_string(*id) + " is not a node of the tree");
      const auto& nb = adj[std::size_t(jn)];
      if (std::find(nb.begin(), nb.end(), *id) == nb.end())
        throw InvalidData(r.child->where + ": node " + std::to_string(*id) + " is not adjacent to joint node " + std::to_string(jn));
      if (t.nodes[std::size_t(jn)].parent == *id)
        throw InvalidData(r.child->where + ": node " + std::to_string(*id) + " is the parent of node " + std::to_string(jn) +
                          ": limbs hang away from the root (rotate the parent joint instead)");
      for (int c : ch[std::size_t(j)])
        if (arm.joints[std::size_t(c)].edge_child == *id) bones.push_back(c);
    } else {
      const int cn = resolve_node(*r.child, t, &arm);
      int c = arm.joint_of_node(cn);
      while (c >= 0 && arm.joints[std::size_t(c)].parent != j) c = arm.joints[std::size_t(c)].parent;
      if (c < 0) throw InvalidData(r.child->where + ": joint '" + std::get<std::string>(r.child->ref) + "' is not below joint '" + arm.joints[std::size_t(j)].name + "'");
      bones.push_back(c);
    }
    for (int b : bones) bp.local[std::size_t(b)] = r.rotation * bp.local[std::size_t(b)];
  }
  for (const IkGoal& g : p.ik) solve_ik(t, arm, bp, g);
  return bp;
}

std::vector<Vec3> pose_positions(const SkeletonTree& t, const Armature& arm, const BonePose& bp, const PoseOptions& opt) {
  const auto maps = pose_transforms(t, arm, bp, opt);
  std::vector<Vec3> out(t.nodes.size());
  for (std::size_t n = 0; n < t.nodes.size(); ++n) out[n] = t.grid.world_to_index(maps[n] * rest_world(t, int(n)));
  return out;
}

void apply_transforms(SkeletonTree& t, const std::vector<Eigen::Isometry3d>& maps) {
  for (std::size_t n = 0; n < t.nodes.size(); ++n) {
    t.nodes[n].position = t.grid.world_to_index(maps[n] * rest_world(t, int(n)));
    t.nodes[n].rotation = Quaterniond(maps[n].rotation()).normalized();
  }
}

std::vector<Eigen::Isometry3d> pose_transforms(const SkeletonTree& t, const Armature& arm, const BonePose& bp,
                                               const PoseOptions& opt) {
  const BoneTransforms T = forward_kinematics(t, arm, bp.local, bp.root_translation);
  std::vector<Eigen::Isometry3d> out(t.nodes.size());
  const double s = t.metric.unit_mm(t.grid);  // mm per radius unit (chamfer unit, or 1 for mm)
  const bool blend = opt.blend || (t.rig && t.rig->blend);  // a rig says how it bends
  for (std::size_t n = 0; n < t.nodes.size(); ++n) {
    const Vec3 p = rest_world(t, int(n));
    const int b = arm.node_bone[n];
    Eigen::Isometry3d M = T[std::size_t(b)];
    if (blend) {
      // Near the head of its bone a node turns only part of the way: by w(d) = smoothstep(d/L)
      // of its bone's rotation, d its distance from the head, L the blend length. The chain then
      // leaves the joint along the parent bone and curves onto the rotated bone, instead of a
      // kink that piles balls up inside the bend and opens the outside.
      const Joint& jb = arm.joints[std::size_t(b)];
      if (jb.parent >= 0) {
        const int head = arm.joints[std::size_t(jb.parent)].node;
        const double L = opt.blend_length * std::max(1.0, t.nodes[std::size_t(head)].dt) * s;
        const double d = (p - rest_world(t, head)).norm();
        if (d < L) {
          const double u = d / L, w = u * u * (3 - 2 * u);
          const Vec3 h = rest_world(t, head);
          Eigen::Isometry3d r = Eigen::Isometry3d::Identity();
          r.translate(h);
          r.rotate(Quaterniond::Identity().slerp(w, bp.local[std::size_t(b)]));
          r.translate(-h);
          M = T[std::size_t(jb.parent)] * r;
        }
      }
    }
    out[n] = M;
  }
  return out;
}

namespace {

LabelReader& label_reader() {
  static LabelReader r;
  return r;
}

std::string mm3(const Vec3& v) {
  char b[96];
  std::snprintf(b, sizeof b, "(%.4g, %.4g, %.4g)", v.x(), v.y(), v.z());
  return b;
}

// The node a world point names: the nearest joint of the armature, after checking that the
// point lies in the object (the tree's rest balls).
int node_at(const SkeletonTree& t, const Armature& arm, const Vec3& world, const std::string& where) {
  if (!world.allFinite()) throw InvalidData(where + ": the point is not finite");
  const BallTest test(t.metric, t.grid);
  const Vec3 pi = t.grid.world_to_index(world);
  const Index3 q{int(std::lround(std::clamp(pi.x(), -1e6, 1e6))), int(std::lround(std::clamp(pi.y(), -1e6, 1e6))),
                 int(std::lround(std::clamp(pi.z(), -1e6, 1e6)))};
  bool inside = false;
  double best = 1e300;
  int best_node = 0;
  const double unit = t.metric.unit_mm(t.grid);
  for (std::size_t i = 0; i < t.nodes.size() && !inside; ++i) {
    const TreeNode& n = t.nodes[i];
    const Ball b{Vec3(n.voxel[0], n.voxel[1], n.voxel[2]), n.dt};
    if (test.contains(b, q)) inside = true;
    const double gap = (t.grid.index_to_world(b.centre) - world).norm() - n.dt * unit;
    if (gap < best) best = gap, best_node = int(i);
  }
  if (!inside) {
    // Walk from the point towards the nearest ball's centre to its first voxel inside.
    const TreeNode& n = t.nodes[std::size_t(best_node)];
    const Vec3 c(n.voxel[0], n.voxel[1], n.voxel[2]);
    const Ball b{c, n.dt};
    Index3 v = n.voxel;
    const double len = (pi - c).norm();
    for (double s = 0; s <= len; s += 0.25) {
      const Vec3 p = pi + (c - pi) * (s / std::max(len, 1e-12));
      const Index3 r{int(std::lround(p.x())), int(std::lround(p.y())), int(std::lround(p.z()))};
      if (test.contains(b, r)) {
        v = r;
        break;
      }
    }
    throw InvalidData(where + ": the point " + mm3(world) + " mm lies outside the object; the nearest object voxel is (" +
                      std::to_string(v[0]) + ", " + std::to_string(v[1]) + ", " + std::to_string(v[2]) + ") at " +
                      mm3(t.grid.index_to_world(Vec3(v[0], v[1], v[2]))) + " mm");
  }
  int jbest = 0;
  double dbest = 1e300;
  for (std::size_t j = 0; j < arm.joints.size(); ++j) {
    const double d = (rest_world(t, arm.joints[j].node) - world).squaredNorm();
    if (d < dbest) dbest = d, jbest = int(j);
  }
  return arm.joints[std::size_t(jbest)].node;
}

void resolve_ref(NodeRef& r, const SkeletonTree& t, const Armature& arm) {
  if (!r.at) return;
  r.ref = node_at(t, arm, *r.at, r.where);
  r.at.reset();
}

// The limb a set of nodes forms: the entry node (in the set, parent not) with the most nodes of
// the set below it. Returns {joint node, child node}.
std::pair<int, int> limb_of_set(const SkeletonTree& t, const std::vector<char>& in, const std::string& where,
                                const std::string& what) {
  const std::size_t n = t.nodes.size();
  std::vector<long long> count(n, 0);
  for (std::size_t i = n; i-- > 0;) {  // children have larger ids
    count[i] += in[i];
    const int p = t.nodes[i].parent;
    if (p >= 0 && in[std::size_t(p)] && in[i]) count[std::size_t(p)] += count[i];
  }
  int best = -1;
  for (std::size_t i = 0; i < n; ++i) {
    const int p = t.nodes[i].parent;
    if (!in[i]) continue;
    if (p < 0) continue;
    if (in[std::size_t(p)]) continue;
    if (best < 0 || count[i] > count[std::size_t(best)]) best = int(i);
  }
  if (best < 0) {
    for (std::size_t i = 0; i < n; ++i)
      if (in[i]) throw InvalidData(where + ": " + what + " holds the tree's root: a limb hangs from the rest of the body");
    throw InvalidData(where + ": " + what + " holds no node of the skeleton");
  }
  return {t.nodes[std::size_t(best)].parent, best};
}

}  // namespace

void set_label_reader(LabelReader reader) { label_reader() = std::move(reader); }

bool has_places(const Pose& p) {
  for (const auto& r : p.rotations)
    if (r.joint.at || r.plane || r.label) return true;
  for (const auto& g : p.ik)
    if (g.end.at) return true;
  for (const auto& e : p.edits)
    if (e.node.at || (e.to && e.to->at)) return true;
  return false;
}

void resolve_places(Pose& p, const SkeletonTree& t, const Armature& arm) {
  for (LimbRotation& r : p.rotations) {
    if (r.plane) {
      const PlaneLimb& pl = *r.plane;
      // Tree edges that cross the plane with the child on the normal's side; the one whose
      // crossing lies nearest the plane's point.
      double best = 1e300;
      int child = -1;
      bool root_side = false;
      for (std::size_t i = 0; i < t.nodes.size(); ++i) {
        const int par = t.nodes[i].parent;
        if (par < 0) continue;
        const Vec3 a = rest_world(t, par), b = rest_world(t, int(i));
        const double da = (a - pl.point).dot(pl.normal), db = (b - pl.point).dot(pl.normal);
        if ((da > 0) == (db > 0)) continue;
        const Vec3 x = a + (b - a) * (da / (da - db));
        const double d = (x - pl.point).norm();
        if (d < best) best = d, child = int(i), root_side = da > 0;
      }
      if (child < 0) throw InvalidData(r.joint.where + ": the plane misses the object (no skeleton edge crosses it)");
      if (root_side)
        throw InvalidData(r.joint.where + ": the normal points towards the tree's root; point it at the limb to turn");
      r.joint.ref = t.nodes[std::size_t(child)].parent;
      r.child = NodeRef{child, r.joint.where, std::nullopt};
      r.plane.reset();
    } else if (r.label) {
      if (!label_reader()) throw InvalidData(r.joint.where + ": this program cannot read label maps");
      const Mask m = label_reader()(r.label->labels, r.label->label);
      if (m.dims() != t.grid.dims)
        throw InvalidData(r.joint.where + ": the label map '" + r.label->labels.string() + "' is " +
                          std::to_string(m.nx()) + "x" + std::to_string(m.ny()) + "x" + std::to_string(m.nz()) +
                          ", the tree's grid " + std::to_string(t.grid.dims[0]) + "x" + std::to_string(t.grid.dims[1]) +
                          "x" + std::to_string(t.grid.dims[2]));
      std::vector<char> in(t.nodes.size(), 0);
      for (std::size_t i = 0; i < t.nodes.size(); ++i) {
        const Index3& v = t.nodes[i].voxel;
        in[i] = m(v[0], v[1], v[2]) != 0;
      }
      char lab[32];
      std::snprintf(lab, sizeof lab, "%g", r.label->label);
      const auto [joint, child] = limb_of_set(t, in, r.joint.where, std::string("label ") + lab);
      r.joint.ref = joint;
      r.child = NodeRef{child, r.joint.where, std::nullopt};
      r.label.reset();
    } else {
      resolve_ref(r.joint, t, arm);
    }
  }
  for (IkGoal& g : p.ik) resolve_ref(g.end, t, arm);
  for (RadiusEdit& e : p.edits) {
    resolve_ref(e.node, t, arm);
    if (e.to) resolve_ref(*e.to, t, arm);
  }
}

SkeletonTree apply_pose(const SkeletonTree& rest, const Pose& given, const PoseOptions& opt) {
  SkeletonTree t = with_new_limbs(rest, given.edits);
  Pose pose = given;
  if (has_places(pose)) resolve_places(pose, t, build_armature(t, {.tolerance = opt.tolerance}));
  for (const auto& r : pose.rotations)
    if (std::holds_alternative<int>(r.joint.ref)) resolve_node(r.joint, t, nullptr);  // names the place
  for (const auto& g : pose.ik)
    if (std::holds_alternative<int>(g.end.ref)) resolve_node(g.end, t, nullptr);
  ArmatureOptions ao{.tolerance = opt.tolerance, .extra_joints = referenced_joint_nodes(pose)};
  const Armature arm = build_armature(t, ao);
  const BonePose bp = resolve_pose(pose, t, arm);
  const auto dt = edited_radii(t, pose.edits);
  apply_transforms(t, pose_transforms(t, arm, bp, opt));
  for (std::size_t i = 0; i < t.nodes.size(); ++i) t.nodes[i].dt = dt[i];
  return t;
}

}  // namespace voxrig
