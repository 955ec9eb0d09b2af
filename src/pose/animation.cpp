#include "voxrig/pose/animation.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "../core/json_util.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/core/memory.hpp"

namespace voxrig {

using namespace json_util;
using Eigen::Quaterniond;

Animation parse_animation(const json& j, const std::string& src, const std::filesystem::path& base) {
  Animation a;
  if (!j.is_object()) bad(src, "top level", "expected a JSON object");
  const json& fmt = field(j, "format", src, "");
  if (!fmt.is_string() || fmt.get<std::string>() != "voxrig-animation")
    bad(src, "format", "not a voxrig animation (expected \"voxrig-animation\")");
  if (const json* v = optional_field(j, "version"))
    if (integer(*v, src, "version") != 1) bad(src, "version", "unsupported version (this voxrig reads 1)");
  if (const json* f = optional_field(j, "fps")) {
    a.fps = number(*f, src, "fps");
    if (!(a.fps > 0 && a.fps <= 1000)) bad(src, "fps", "must be in (0, 1000]");
  }
  if (const json* d = optional_field(j, "duration")) {
    a.duration = number(*d, src, "duration");
    if (a.duration < 0) bad(src, "duration", "must be >= 0 seconds");
  }
  if (const json* in = optional_field(j, "interpolation")) {
    const std::string s = in->is_string() ? in->get<std::string>() : "";
    if (s == "linear" || s == "LINEAR") a.interpolation = Interpolation::linear;
    else if (s == "step" || s == "STEP") a.interpolation = Interpolation::step;
    else if (s == "smooth" || s == "SMOOTH") a.interpolation = Interpolation::smooth;
    else bad(src, "interpolation", "use linear, step or smooth");
  }
  const json& keys = field(j, "keyframes", src, "");
  if (!keys.is_array() || keys.empty()) bad(src, "keyframes", "expected a non-empty array");
  for (std::size_t i = 0; i < keys.size(); ++i) {
    const std::string w = "keyframes[" + std::to_string(i) + "]";
    Keyframe k;
    k.time = number(field(keys[i], "time", src, w), src, w + ".time");
    if (k.time < 0) bad(src, w + ".time", "must be >= 0 seconds");
    if (!a.keys.empty() && k.time <= a.keys.back().time)
      bad(src, w + ".time", "keyframes out of order: " + std::to_string(k.time) + " s is not after " +
                                std::to_string(a.keys.back().time) + " s");
    const json& p = field(keys[i], "pose", src, w);
    if (p.is_string()) {
      const std::filesystem::path pp = base / p.get<std::string>();
      std::error_code ec;
      if (!std::filesystem::is_regular_file(pp, ec))
        throw IoError(src + ": " + w + ".pose: cannot open the pose file '" + pp.string() + "'");
      k.pose = read_pose(pp);
    } else if (!p.is_object()) {
      bad(src, w + ".pose", "expected a pose object or the path of a pose file");
    } else {
      k.pose = parse_pose(p, src + ": " + w + ".pose", base);
    }
    for (const auto& e : k.pose.edits)
      if (e.type == RadiusEdit::Type::add_limb)
        bad(src, w + ".pose.edits", "add_limb changes the tree: put it in the animation's top-level \"edits\"");
    a.keys.push_back(std::move(k));
  }
  if (const json* e = optional_field(j, "edits")) a.edits = parse_pose({{"edits", *e}}, src).edits;
  return a;
}

Animation read_animation(const std::filesystem::path& path) {
  return parse_animation(parse_file(path.string()), path.string(), path.parent_path());
}

Rig make_rig(const SkeletonTree& rest, const Animation& anim, double tolerance) {
  Rig r;
  r.tree = with_new_limbs(rest, anim.edits);
  ArmatureOptions ao{.tolerance = tolerance};
  std::optional<Armature> plain;
  for (const auto& key : anim.keys) {
    r.poses.push_back(key.pose);
    Pose& pose = r.poses.back();
    if (has_places(pose)) {
      if (!plain) plain = build_armature(r.tree, ao);
      resolve_places(pose, r.tree, *plain);
    }
  }
  for (const auto& pose : r.poses) {
    const Keyframe k{0, pose};
    for (const auto& rot : k.pose.rotations)
      if (std::holds_alternative<int>(rot.joint.ref)) resolve_node(rot.joint, r.tree, nullptr);  // names the place
    for (const auto& g : k.pose.ik)
      if (std::holds_alternative<int>(g.end.ref)) resolve_node(g.end, r.tree, nullptr);
    for (int id : referenced_joint_nodes(k.pose)) ao.extra_joints.push_back(id);
  }
  r.armature = build_armature(r.tree, ao);
  return r;
}

namespace {
Quaterniond slerp_short(const Quaterniond& a, Quaterniond b, double t) {
  if (a.dot(b) < 0) b.coeffs() = -b.coeffs();
  return a.slerp(t, b).normalized();
}
}  // namespace

Clip bake(const Animation& anim, const Rig& rig) {
  const SkeletonTree& t = rig.tree;
  const Armature& arm = rig.armature;
  // The frame count in double: T * fps of 4294967300 wrapped to 5 frames as an int, and
  // 4294967295 + 1 to "no frames".
  const double T = anim.duration >= 0 ? anim.duration : anim.keys.back().time;
  const double frames_d = std::floor(T * anim.fps + 0.5) + 1;
  constexpr double kMaxFrames = 100000;
  if (!(frames_d <= kMaxFrames)) {
    char b[160];
    std::snprintf(b, sizeof b, "animation: more than %.0f frames (%.6g s at %.6g fps)", kMaxFrames, T, anim.fps);
    throw InvalidData(b);
  }
  if (!(frames_d >= 1)) throw InvalidData("animation: no frames");
  const int frames = int(frames_d);
  // Radii are stored per key and per frame only when some key edits them (they are most of a
  // baked clip's memory: a double per node). What is stored is charged to the memory budget.
  bool radius_edits = !anim.edits.empty();
  for (std::size_t ki = 0; ki < anim.keys.size() && !radius_edits; ++ki) {
    const Pose& kp = rig.poses.size() == anim.keys.size() ? rig.poses[ki] : anim.keys[ki].pose;
    radius_edits = !kp.edits.empty();
  }
  const std::uint64_t per_pose = std::uint64_t(arm.joints.size()) * sizeof(Quaterniond) + sizeof(Vec3) +
                                 (radius_edits ? std::uint64_t(t.nodes.size()) * sizeof(double) : 0);
  check_memory(checked_mul(std::uint64_t(anim.keys.size()) + std::uint64_t(frames), per_pose, "the baked animation"),
               "an animation of " + std::to_string(anim.keys.size()) + " keyframes and " + std::to_string(frames) +
                   " frames on " + std::to_string(arm.joints.size()) + " joints");
  std::vector<BonePose> key_pose;
  std::vector<std::vector<double>> key_dt;
  key_pose.reserve(anim.keys.size());
  for (std::size_t ki = 0; ki < anim.keys.size(); ++ki) {
    const Pose& kp = rig.poses.size() == anim.keys.size() ? rig.poses[ki] : anim.keys[ki].pose;
    key_pose.push_back(resolve_pose(kp, t, arm));
    if (radius_edits) {
      std::vector<RadiusEdit> e = anim.edits;
      e.insert(e.end(), kp.edits.begin(), kp.edits.end());
      key_dt.push_back(edited_radii(t, e));
    }
  }
  Clip c;
  c.fps = anim.fps;
  c.interpolation = anim.interpolation;
  c.local.reserve(std::size_t(frames));
  c.root.reserve(std::size_t(frames));
  // Keyframe times increase and so do frame times: one pass over the keys for all frames.
  std::size_t k1 = 0;
  for (int f = 0; f < frames; ++f) {
    const double time = f / anim.fps;
    while (k1 < anim.keys.size() && anim.keys[k1].time < time) ++k1;
    std::size_t a = k1 == 0 ? 0 : k1 - 1, b = k1;
    if (b >= anim.keys.size()) b = a = anim.keys.size() - 1;
    if (b < anim.keys.size() && anim.keys[b].time == time) a = b;
    double u = 0;
    if (b != a) u = (time - anim.keys[a].time) / (anim.keys[b].time - anim.keys[a].time);
    if (anim.interpolation == Interpolation::step) u = 0;
    if (anim.interpolation == Interpolation::smooth) u = u * u * (3 - 2 * u);
    std::vector<Quaterniond> local(arm.joints.size());
    for (std::size_t j = 0; j < local.size(); ++j) local[j] = slerp_short(key_pose[a].local[j], key_pose[b].local[j], u);
    c.local.push_back(std::move(local));
    c.root.push_back((1 - u) * key_pose[a].root_translation + u * key_pose[b].root_translation);
    if (radius_edits) {
      std::vector<double> dt(t.nodes.size());
      for (std::size_t n = 0; n < dt.size(); ++n) dt[n] = (1 - u) * key_dt[a][n] + u * key_dt[b][n];
      c.dt.push_back(std::move(dt));
    }
  }
  return c;
}

SkeletonTree frame_tree(const Rig& rig, const Clip& clip, int frame, const PoseOptions& opt) {
  if (frame < 0 || frame >= clip.frames())
    throw InvalidArgument("frame " + std::to_string(frame) + " is outside the animation's " +
                          std::to_string(clip.frames()) + " frames");
  SkeletonTree t = rig.tree;
  const BonePose bp{clip.local[std::size_t(frame)], clip.root[std::size_t(frame)]};
  apply_transforms(t, pose_transforms(rig.tree, rig.armature, bp, opt));
  if (!clip.dt.empty())
    for (std::size_t i = 0; i < t.nodes.size(); ++i) t.nodes[i].dt = clip.dt[std::size_t(frame)][i];
  return t;
}

namespace {

int node_of_joint_name(const std::string& name, const std::string& src) {
  if (name == "root") return -1;
  const auto us = name.rfind('_');
  const std::string prefix = us == std::string::npos ? "" : name.substr(0, us);
  if (prefix != "root" && prefix != "branch" && prefix != "end" && prefix != "bend")
    throw InvalidData(src + ": joint '" + name + "' is not a voxrig joint name: made for a different armature");
  try {
    std::size_t used = 0;
    const int id = std::stoi(name.substr(us + 1), &used);
    if (used != name.size() - us - 1 || id < 0) throw std::invalid_argument(name);
    return id;
  } catch (const std::logic_error&) {
    throw InvalidData(src + ": joint '" + name + "' is not a voxrig joint name: made for a different armature");
  }
}

void check_same_armature(const Armature& arm, const std::vector<std::string>& names, const std::vector<int>& parents,
                         const std::string& src) {
  if (names.empty() || parents.front() >= 0 || arm.joints.empty() || names.front() != arm.joints.front().name)
    throw InvalidData(src + ": made for a different armature: its root is '" + (names.empty() ? "" : names.front()) + "'");
  for (std::size_t i = 0; i < names.size(); ++i) {
    const int j = arm.find(names[i]);
    if (j < 0) throw InvalidData(src + ": made for a different armature: this tree has no joint '" + names[i] + "'");
    const std::string want = arm.joints[std::size_t(j)].parent < 0 ? "" : arm.joints[std::size_t(arm.joints[std::size_t(j)].parent)].name;
    const std::string got = parents[i] < 0 ? "" : names[std::size_t(parents[i])];
    if (want != got)
      throw InvalidData(src + ": made for a different armature: joint '" + names[i] + "' hangs from '" + got +
                        "' there and from '" + want + "' here");
  }
  for (const Joint& jt : arm.joints)
    if (std::find(names.begin(), names.end(), jt.name) == names.end())
      throw InvalidData(src + ": made for a different armature: it lacks joint '" + jt.name + "'");
}

}  // namespace

Rig rig_for_joint_names(const SkeletonTree& rest, const std::vector<std::string>& names, const std::vector<int>& parents,
                        const std::string& src) {
  std::vector<int> ids;
  for (const std::string& n : names) {
    const int id = node_of_joint_name(n, src);
    if (id >= int(rest.nodes.size()))
      throw InvalidData(src + ": made for a different armature: joint '" + n + "' names a node this tree lacks");
    if (id >= 0) ids.push_back(id);
  }
  Rig r;
  r.tree = rest;
  r.armature = build_armature(rest, {.joint_nodes = ids, .exact = true});
  check_same_armature(r.armature, names, parents, src);
  return r;
}

Clip rest_clip(const Rig& rig) {
  Clip c;
  c.local.push_back(std::vector<Quaterniond>(rig.armature.joints.size(), Quaterniond::Identity()));
  c.root.push_back(Vec3::Zero());
  return c;
}

}  // namespace voxrig
