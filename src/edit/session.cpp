#include "voxrig/edit/session.hpp"

#include "voxrig/core/segment.hpp"
#include "voxrig/rig/rig.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <sstream>

#include <unistd.h>

#include "../core/json_util.hpp"
#include "voxrig/core/atomic_file.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/filter/filter.hpp"
#include "voxrig/interchange/bvh.hpp"
#include "voxrig/interchange/gltf.hpp"
#include "voxrig/pipeline/animate.hpp"
#include "voxrig/pose/animation.hpp"
#include "voxrig/pose/armature.hpp"
#include "voxrig/pose/limb.hpp"
#include "voxrig/render/render.hpp"
#include "voxrig/render/video.hpp"
#include "voxrig/tree/tree_io.hpp"

namespace voxrig {

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

constexpr const char* kPoseFormat = "voxrig-pose";

json empty_pose() { return {{"format", kPoseFormat}, {"rotations", json::array()}, {"edits", json::array()}}; }

// Every number in a request must be finite (JSON has no NaN, but 1e999 parses as infinity).
void check_finite(const json& j, const std::string& where) {
  if (j.is_number_float() && !std::isfinite(j.get<double>()))
    throw InvalidArgument("'" + where + "' is not a finite number");
  if (j.is_object())
    for (auto it = j.begin(); it != j.end(); ++it) check_finite(it.value(), it.key());
  if (j.is_array())
    for (const auto& v : j) check_finite(v, where);
}

double number_field(const json& j, const char* key, const std::string& op) {
  if (!j.contains(key) || !j[key].is_number())
    throw InvalidArgument(op + ": '" + key + "' must be a number");
  const double v = j[key].get<double>();
  if (!std::isfinite(v)) throw InvalidArgument(op + ": '" + key + "' is not a finite number");
  return v;
}

std::string op_name(const json& op) {
  if (!op.is_object()) throw InvalidArgument("expected a JSON object");
  if (!op.contains("op") || !op["op"].is_string()) throw InvalidArgument("'op' must name the operation");
  return op["op"].get<std::string>();
}

std::string merge_key(const json& j) {
  if (j.is_object() && j.contains("merge")) {
    if (!j["merge"].is_string()) throw InvalidArgument("'merge' must be a string");
    return j["merge"].get<std::string>();
  }
  return {};
}

// A node reference of a request: a node id of this tree, or a joint name.
json node_ref(const json& op, const char* key, const SkeletonTree& tree, const std::string& what) {
  if (!op.contains(key)) throw InvalidArgument(what + ": '" + key + "' is missing");
  const json& v = op[key];
  if (v.is_number_integer()) {
    const long long id = v.get<long long>();
    if (id < 0 || id >= (long long)tree.nodes.size())
      throw InvalidArgument(what + ": node " + std::to_string(id) + " does not exist (the tree has " +
                            std::to_string(tree.nodes.size()) + " nodes, 0.." +
                            std::to_string(tree.nodes.size() - 1) + ")");
    return v;
  }
  if (v.is_string()) return v;
  throw InvalidArgument(what + ": '" + key + "' must be a node id or a joint name");
}

struct Job {
  int id = 0;
  std::string format, output;
  mutable std::mutex mu;
  std::string state = "running", stage = "starting", error;
  double fraction = 0;
  std::thread thread;
  json to_json() const {
    std::lock_guard<std::mutex> lock(mu);
    json j{{"job", id}, {"format", format}, {"output", output}, {"state", state}, {"stage", stage}, {"fraction", fraction}};
    if (!error.empty()) j["error"] = error;
    return j;
  }
};

class JobProgress : public Progress {
 public:
  explicit JobProgress(Job& j) : job_(j) {}
  void update(std::string_view stage, double fraction) override {
    std::lock_guard<std::mutex> lock(job_.mu);
    job_.stage = std::string(stage);
    job_.fraction = std::clamp(fraction, 0.0, 1.0);
  }

 private:
  Job& job_;
};

}  // namespace

namespace {

// A name inside `folder`: relative, no "..", no NUL, each part a legal length, and not leading
// out through a symbolic link. InvalidArgument otherwise (the server answers 400).
fs::path inside_folder(const fs::path& folder, const std::string& name) {
  if (name.empty()) throw InvalidArgument("give a file name");
  if (name.find('\0') != std::string::npos) throw InvalidArgument("a file name cannot hold a NUL byte");
  const fs::path p(name);
  if (p.is_absolute() || p.has_root_name() || p.has_root_directory())
    throw InvalidArgument("'" + name + "': give a name inside the output folder, not an absolute path");
  for (const auto& part : p) {
    if (part == "..") throw InvalidArgument("'" + name + "': paths outside the output folder are refused");
    if (part.native().size() > 255)
      throw InvalidArgument("'" + name.substr(0, 40) + "...': a file name is at most 255 bytes (this one has " +
                            std::to_string(part.native().size()) + ")");
  }
  if (name.size() > 1024) throw InvalidArgument("a file name is at most 1024 bytes");
  const fs::path base = fs::weakly_canonical(folder);
  std::error_code ec;
  const fs::path full = fs::weakly_canonical(base / p, ec);
  if (ec) throw InvalidArgument("'" + name + "': " + ec.message());
  // A symbolic link inside the folder may still lead out of it.
  auto [b, f] = std::mismatch(base.begin(), base.end(), full.begin(), full.end());
  if (b != base.end()) throw InvalidArgument("'" + name + "': paths outside the output folder are refused");
  return full;
}

// A pose names label maps by file ("labels"): the editor reads them inside its folder only, so a
// pose from the page or from a loaded file cannot make it open (or probe) any other file.
json confined_pose(json pose, const fs::path& folder) {
  if (!pose.is_object() || !pose.contains("rotations") || !pose["rotations"].is_array()) return pose;
  for (json& r : pose["rotations"])
    if (r.is_object() && r.contains("labels") && r["labels"].is_string())
      r["labels"] = inside_folder(folder, r["labels"].get<std::string>()).string();
  return pose;
}

}  // namespace

struct EditSession::Impl {
  mutable std::mutex mu;
  EditOptions opt;
  std::string input;
  bool tree_input = false;
  std::optional<ObjectField> field;  // volume input
  // The rig's field: rig_field()'s of the input (small enclosed cavities filled, a noisy surface's
  // majority vote), made the first time a rig needs it; unset where it is the input's own.
  std::optional<ObjectField> rig_field;
  bool rig_field_made = false;
  SkeletonTree rest;
  std::size_t skeletal = 0, thinness_voxels = 0, cmb_voxels = 0, rest_pieces = 0;
  std::string templ = "none", template_note;  // the rig's template (RigStats), for the page
  Quality quality;
  EditSnapshot cur;
  std::vector<EditSnapshot> undo, redo;
  std::string last_merge;
  long version = 0;
  std::optional<double> max_thinness;
  // Caches, valid for `version`.
  long posed_version = -1;
  SkeletonTree posed;
  long posed_mask_version = -1;
  Mask posed_mask;
  std::size_t posed_voxels = 0;
  long anim_version = -1;
  std::optional<Rig> rig;
  Clip clip;
  std::map<std::string, std::pair<long, std::string>> meshes;  // which -> (version, bytes)
  Mask rest_mask;
  // Jobs.
  std::map<int, std::shared_ptr<Job>> jobs;
  int next_job = 1;

  // The object: the input's (volume input), or the rest regrowth (a tree input's never changes).
  const Mask& object() const { return field ? field->mask : rest_mask; }

  RegrowOptions regrow_options() const { return {.fill_stretched_edges = opt.pose.blend}; }

  // The field a rig is made from (rig_from_mask()'s, by rig_field()), made once.
  const ObjectField& rig_object_field(const EditSnapshot& s) {
    if (!rig_field_made) {
      RigOptions ro = opt.rig_options;
      ro.significance = s.significance;
      ro.bones = s.bones;
      RigField f = voxrig::rig_field(field->mask, s.skeleton, s.tree, ro, null_progress(), nullptr, nullptr, input);
      if (!f.own) rig_field.emplace(std::move(f.field));
      rig_field_made = true;
    }
    return rig_field ? *rig_field : *field;
  }

  // The skeleton and tree for the snapshot's parameters (volume input).
  void rebuild(const EditSnapshot& s) {
    if (!field) return;
    const ObjectField& from = s.rig ? rig_object_field(s) : *field;  // as rig_from_mask() fills it
    const Skeleton sk = skeleton_from_field(from, s.skeleton);
    SkeletonTree t = build_skeleton_tree(sk, s.tree);
    if (s.rig) {
      const RestObject obj = rest_object(from);
      RigOptions ro = opt.rig_options;
      ro.significance = s.significance;
      ro.bones = s.bones;
      RigStats st;
      t = build_rig(t, ro, &obj, null_progress(), &st);
      templ = st.templ, template_note = st.template_note;
    } else {
      templ = "none", template_note.clear();
    }
    Mask m = reconstruct(t, regrow_options());
    quality = compare(field->mask, m);
    rest_pieces = count_components(m);
    rest = std::move(t);
    rest_mask = std::move(m);
    skeletal = sk.voxels.size();
    thinness_voxels = sk.thinness_voxels;
    cmb_voxels = sk.cmb_voxels;
  }

  bool same_tree(const EditSnapshot& a, const EditSnapshot& b) const {
    return a.skeleton.thinness == b.skeleton.thinness && a.tree.alpha == b.tree.alpha &&
           a.skeleton.lossless == b.skeleton.lossless && a.rig == b.rig &&
           (!a.rig || (a.significance == b.significance && a.bones == b.bones));
  }

  // Moves to snapshot `next` (rebuilding the tree when its parameters differ). Every cache but
  // the input's object mesh is kept for one version, so nothing else needs dropping.
  void enter(const EditSnapshot& next) {
    if (!same_tree(next, cur)) rebuild(next);
    cur = next;
    ++version;
  }

  // Undo (from = undo, to = redo) or redo (the other way round).
  void step(std::vector<EditSnapshot>& from, std::vector<EditSnapshot>& to, const char* what) {
    if (from.empty()) throw InvalidArgument(std::string("nothing to ") + what);
    EditSnapshot target = std::move(from.back());
    from.pop_back();
    to.push_back(cur);
    enter(target);
    last_merge.clear();
  }

  // Records a change: `next` becomes the state, the old one goes on the undo stack unless the
  // change merges with the previous one.
  void commit(EditSnapshot next, const std::string& merge) {
    const EditSnapshot before = cur;
    enter(next);
    if (merge.empty() || merge != last_merge) undo.push_back(before);
    redo.clear();
    last_merge = merge;
  }

  Pose parsed_pose(const json& doc) const { return parse_pose(confined_pose(doc, opt.out_dir), "the pose"); }

  const SkeletonTree& posed_tree() {
    if (posed_version != version) {
      posed = apply_pose(rest, parsed_pose(cur.pose), opt.pose);
      posed_version = version;
    }
    return posed;
  }

  const Mask& posed_regrowth() {
    if (posed_mask_version != version) {
      const bool rest_pose = cur.pose.value("rotations", json::array()).empty() &&
                             cur.pose.value("edits", json::array()).empty() && !cur.pose.contains("root_translation") &&
                             cur.pose.value("ik", json::array()).empty();
      posed_mask = rest_pose ? rest_mask : reconstruct(posed_tree(), regrow_options());
      posed_voxels = count_nonzero(posed_mask);
      posed_mask_version = version;
    }
    return posed_mask;
  }

  std::size_t posed_count() {
    posed_regrowth();
    return posed_voxels;
  }

  json animation_doc(const EditSnapshot& s) const {
    json keys = json::array();
    for (const auto& [t, p] : s.keys) keys.push_back({{"time", t}, {"pose", p}});
    return {{"format", "voxrig-animation"}, {"version", 1}, {"fps", s.fps}, {"interpolation", "linear"},
            {"keyframes", keys}};
  }

  // The rig and clip of the keyframes (or of the current pose alone when there is none).
  void animation() {
    if (anim_version == version) return;
    json doc = animation_doc(cur);
    if (cur.keys.empty()) doc["keyframes"] = json::array({{{"time", 0}, {"pose", cur.pose}}});
    const Animation a = parse_animation(doc, "the animation", opt.out_dir);
    rig = make_rig(rest, a, opt.pose.tolerance);
    clip = bake(a, *rig);
    anim_version = version;
  }

  int frame_at(double time) {
    animation();
    if (!std::isfinite(time) || time < 0) throw InvalidArgument("time must be a finite number of seconds >= 0");
    return std::clamp(int(std::lround(time * clip.fps)), 0, clip.frames() - 1);
  }

  // Applies a candidate pose document to the rest tree (InvalidData for a limb the tree does not
  // have), before it becomes the state.
  SkeletonTree checked_pose(const json& doc) const { return apply_pose(rest, parsed_pose(doc), opt.pose); }

  // commit() for a pose change whose posed tree checked_pose() already made: it is the cache.
  void commit_posed(EditSnapshot next, SkeletonTree posed_tree, const std::string& merge) {
    commit(std::move(next), merge);
    posed = std::move(posed_tree);
    posed_version = version;
  }

  json state_json() {
    const Geometry& g = rest.grid;
    json j;
    j["input"] = input;
    j["kind"] = tree_input ? "tree" : "volume";
    j["version"] = version;
    j["geometry"] = {{"dims", g.dims}, {"spacing", g.spacing}, {"origin", g.origin}, {"direction", g.direction}};
    j["metric"] = rest.metric.name();
    j["dt_unit"] = rest.metric.dt_unit();
    j["dt_unit_mm"] = rest.metric.unit_mm(g);
    j["params"] = {{"thinness", cur.skeleton.thinness}, {"alpha", cur.tree.alpha}, {"lossless", cur.skeleton.lossless},
                   {"rig", cur.rig}, {"significance", cur.significance}, {"bones", cur.bones},
                   {"template", to_string(opt.rig_options.templ)},
                   {"editable", !tree_input}};
    if (max_thinness) j["params"]["max_thinness"] = *max_thinness;
    j["counts"] = {{"object_voxels", quality.object}, {"skeletal_voxels", skeletal},
                   {"thinness_voxels", thinness_voxels}, {"cmb_voxels", cmb_voxels},
                   {"nodes", rest.nodes.size()}, {"rest_voxels", quality.rebuilt},
                   {"missing", quality.missing}, {"extra", quality.extra}, {"dice", quality.dice},
                   {"posed_voxels", posed_count()},
                   {"joints", rest.rig ? json(rest.rig->joints.size()) : json(nullptr)},
                   {"pieces", rest_pieces}};
    // The template the rig's joints follow (humanoid, quadruped, none) and, when the automatic
    // choice found none, why.
    j["template"] = templ;
    if (!template_note.empty()) j["template_note"] = template_note;
    j["pose"] = cur.pose;
    json keys = json::array();
    for (const auto& [t, p] : cur.keys) keys.push_back(t);
    j["keys"] = keys;
    j["fps"] = cur.fps;
    j["undo"] = undo.size();
    j["redo"] = redo.size();
    return j;
  }
};

EditSession::EditSession(const VolumeSource& src, const EditOptions& opt, Progress& progress)
    : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  opt.mesh.validate();
  s.opt = opt;
  s.input = src.path;
  std::error_code ec;
  if (!fs::is_directory(opt.out_dir, ec))
    throw IoError("'" + opt.out_dir.string() + "': the output folder does not exist");
  remove_stale_staging(opt.out_dir);  // what an editor killed with -9 left behind
  s.cur.pose = empty_pose();
  if (is_tree_file(src.path)) {
    s.tree_input = true;
    s.rest = read_tree(src.path);
    s.rest_mask = reconstruct(s.rest, s.regrow_options(), progress);
    s.quality = compare(s.object(), s.rest_mask);
    s.rest_pieces = count_components(s.rest_mask);
    s.skeletal = s.rest.nodes.size();
    s.cur.skeleton.metric = s.rest.metric;
    s.cur.skeleton.thinness = s.rest.thinness;
    s.cur.skeleton.lossless = s.rest.lossless;
    s.cur.tree = s.rest.tree_options();
    s.cur.rig = s.rest.rig.has_value();
    if (s.rest.rig) {
      s.cur.significance = s.rest.rig->significance, s.cur.bones = s.rest.rig->bones;
      s.templ = to_string(interchange::template_of(build_armature(s.rest, {})));
    }
    return;
  }
  opt.skeleton.validate();  // before the file is read
  opt.tree.validate();
  Mask m = mask_from_source(src);
  s.cur.skeleton = opt.skeleton.resolve(m.geometry());  // the one check of the first options
  s.cur.tree = opt.tree;
  s.field = field_from_mask(std::move(m), s.cur.skeleton, progress, nullptr, src.path);
  s.max_thinness = s.field->metric.max_thinness();
  opt.rig_options.validate();
  s.cur.rig = opt.rig;
  s.cur.significance = opt.rig_options.significance;
  s.cur.bones = opt.rig_options.bones;
  s.rebuild(s.cur);
}

EditSession::~EditSession() {
  std::vector<std::shared_ptr<Job>> jobs;
  {
    std::lock_guard<std::mutex> lock(impl_->mu);
    for (auto& [id, j] : impl_->jobs) jobs.push_back(j);
  }
  for (auto& j : jobs)
    if (j->thread.joinable()) j->thread.join();
}

json EditSession::state() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->state_json();
}

json EditSession::tree(const std::string& which, std::optional<double> time) const {
  Impl& s = *impl_;
  std::lock_guard<std::mutex> lock(s.mu);
  SkeletonTree frame;
  const SkeletonTree* t = &s.rest;
  if (time) {
    const int f = s.frame_at(*time);
    frame = frame_tree(*s.rig, s.clip, f, s.opt.pose);
    t = &frame;
  } else if (which == "posed") {
    t = &s.posed_tree();
  } else if (which != "rest") {
    throw InvalidArgument("which tree: rest or posed (or a time), not '" + which + "'");
  }
  const Geometry& g = t->grid;
  const double unit = t->metric.unit_mm(g);
  json pos = json::array(), radius = json::array(), radius_mm = json::array(), parent = json::array(),
       rotation = json::array();
  for (const auto& n : t->nodes) {
    const Vec3 w = g.index_to_world(n.position);
    pos.push_back(w.x()), pos.push_back(w.y()), pos.push_back(w.z());
    rotation.push_back(n.rotation.w()), rotation.push_back(n.rotation.x()), rotation.push_back(n.rotation.y()),
        rotation.push_back(n.rotation.z());
    radius.push_back(n.dt);
    radius_mm.push_back(n.dt * unit);
    parent.push_back(n.parent);
  }
  // Joints of the rest tree's armature, with the nodes the pose rotates about.
  ArmatureOptions ao{.tolerance = s.opt.pose.tolerance};
  ao.extra_joints = referenced_joint_nodes(s.parsed_pose(s.cur.pose));
  const Armature arm = build_armature(s.rest, ao);
  json joints = json::array();
  for (const auto& jt : arm.joints)
    joints.push_back({{"name", jt.name}, {"kind", std::string(to_string(jt.kind))}, {"node", jt.node},
                      {"parent", jt.parent < 0 ? json(nullptr) : json(arm.joints[std::size_t(jt.parent)].name)},
                      {"head", jt.parent < 0 ? json(nullptr) : json(arm.joints[std::size_t(jt.parent)].node)},
                      {"child", jt.edge_child}});
  return {{"which", time ? "frame" : which}, {"version", s.version}, {"nodes", t->nodes.size()},
          {"position", pos}, {"radius", radius}, {"radius_mm", radius_mm}, {"parent", parent},
          {"rotation", rotation}, {"root", t->root}, {"joints", joints}, {"rig", s.rest.rig.has_value()}};
}

json EditSession::set_skeleton(const json& p) {
  Impl& s = *impl_;
  std::lock_guard<std::mutex> lock(s.mu);
  if (!p.is_object()) throw InvalidArgument("expected a JSON object");
  check_finite(p, "skeleton");
  if (s.tree_input) throw InvalidArgument("the input is a tree file: its skeleton is fixed (open the volume to choose one)");
  EditSnapshot next = s.cur;
  SkeletonOptions so = next.skeleton.options();
  if (p.contains("thinness")) so.thinness = number_field(p, "thinness", "skeleton");
  if (p.contains("alpha")) next.tree.alpha = number_field(p, "alpha", "skeleton");
  if (p.contains("lossless")) {
    if (!p["lossless"].is_boolean()) throw InvalidArgument("skeleton: 'lossless' must be true or false");
    so.lossless = p["lossless"].get<bool>();
  }
  if (p.contains("rig")) {
    if (!p["rig"].is_boolean()) throw InvalidArgument("skeleton: 'rig' must be true or false");
    next.rig = p["rig"].get<bool>();
  }
  if (p.contains("significance")) next.significance = number_field(p, "significance", "skeleton");
  if (p.contains("bones")) {
    const double b = number_field(p, "bones", "skeleton");
    if (!(b >= 1 && b <= 100000 && b == std::floor(b))) throw InvalidArgument("skeleton: 'bones' must be a whole number from 1 to 100000");
    next.bones = int(b);
  }
  RigOptions{.significance = next.significance, .bones = next.bones}.validate();
  next.skeleton = so.resolve(s.field->metric);  // the one check of a change
  next.tree.validate();
  if (s.same_tree(next, s.cur)) return s.state_json();
  next.pose = empty_pose();  // node ids belong to one tree
  next.keys.clear();
  // commit() rebuilds the tree first, which throws before anything changes (a thinness no
  // voxel passes).
  s.commit(std::move(next), merge_key(p));
  return s.state_json();
}

json EditSession::edit(const json& op) {
  Impl& s = *impl_;
  std::lock_guard<std::mutex> lock(s.mu);
  const std::string name = op_name(op);
  check_finite(op, name);
  EditSnapshot next = s.cur;
  json& pose = next.pose;
  if (name == "rotate") {
    json entry;
    entry["joint"] = node_ref(op, "joint", s.rest, "rotate");
    if (op.contains("child") && !op["child"].is_null()) entry["child"] = node_ref(op, "child", s.rest, "rotate");
    for (const char* k : {"axis", "angle", "quaternion", "euler", "order"})
      if (op.contains(k)) entry[k] = op[k];
    (void)parse_rotation(entry, "rotate", "");
    if (entry["joint"].is_number_integer() && entry.contains("child") && entry["child"].is_number_integer())
      (void)limb_nodes(s.rest, entry["joint"].get<int>(), entry["child"].get<int>());  // a neighbour
    auto& rots = pose["rotations"];
    auto same = [&](const json& r) {
      return r.value("joint", json()) == entry["joint"] && r.value("child", json()) == entry.value("child", json());
    };
    auto it = std::find_if(rots.begin(), rots.end(), same);
    if (it != rots.end()) *it = entry;
    else rots.push_back(entry);
  } else if (name == "scale_radius") {
    const json node = node_ref(op, "node", s.rest, "scale_radius");
    const double factor = number_field(op, "factor", "scale_radius");
    if (factor <= 0 || factor > 100) throw InvalidArgument("scale_radius: 'factor' must be in (0, 100]");
    const double falloff = op.contains("falloff") ? number_field(op, "falloff", "scale_radius") : 0.0;
    if (falloff < 0) throw InvalidArgument("scale_radius: 'falloff' must be >= 0 mm");
    auto& edits = pose["edits"];
    auto it = std::find_if(edits.begin(), edits.end(), [&](const json& e) {
      const std::string t = e.value("type", "");
      return (t == "bulge" || t == "pinch") && e.value("node", json()) == node && e.value("falloff", 0.0) == falloff;
    });
    double f = factor;
    if (it != edits.end()) {
      f *= (*it)["factor"].get<double>();
      edits.erase(it);
    }
    if (std::abs(f - 1.0) > 1e-12)
      edits.push_back({{"type", f >= 1 ? "bulge" : "pinch"}, {"node", node}, {"factor", f}, {"falloff", falloff}});
  } else if (name == "translate") {
    if (!op.contains("root_translation") || !op["root_translation"].is_array() || op["root_translation"].size() != 3)
      throw InvalidArgument("translate: 'root_translation' must be [x, y, z] (mm)");
    for (const auto& v : op["root_translation"])
      if (!v.is_number()) throw InvalidArgument("translate: 'root_translation' must be numbers");
    pose["root_translation"] = op["root_translation"];
  } else if (name == "set_pose") {
    if (!op.contains("pose") || !op["pose"].is_object()) throw InvalidArgument("set_pose: 'pose' must be a pose object");
    pose = op["pose"];
    if (!pose.contains("format")) pose["format"] = kPoseFormat;
  } else if (name == "clear_pose") {
    pose = empty_pose();
  } else {
    throw InvalidArgument("unknown edit '" + name + "' (rotate, scale_radius, translate, set_pose, clear_pose)");
  }
  SkeletonTree posed = s.checked_pose(pose);  // throws with the state untouched
  s.commit_posed(std::move(next), std::move(posed), merge_key(op));
  return s.state_json();
}

json EditSession::keys(const json& op) {
  Impl& s = *impl_;
  std::lock_guard<std::mutex> lock(s.mu);
  const std::string name = op_name(op);
  check_finite(op, name);
  EditSnapshot next = s.cur;
  auto find = [&](double t) {
    return std::find_if(next.keys.begin(), next.keys.end(), [&](const auto& k) { return std::abs(k.first - t) < 1e-9; });
  };
  auto time_of = [&] {
    const double t = number_field(op, "time", "keys " + name);
    if (t < 0 || t > 3600) throw InvalidArgument("keys " + name + ": 'time' must be in [0, 3600] seconds");
    return t;
  };
  if (name == "set") {
    const double t = time_of();
    auto it = find(t);
    if (it != next.keys.end()) it->second = next.pose;
    else next.keys.emplace_back(t, next.pose);
    std::sort(next.keys.begin(), next.keys.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  } else if (name == "delete") {
    auto it = find(time_of());
    if (it == next.keys.end()) throw InvalidArgument("keys delete: no keyframe at that time");
    next.keys.erase(it);
  } else if (name == "goto") {
    auto it = find(time_of());
    if (it == next.keys.end()) throw InvalidArgument("keys goto: no keyframe at that time");
    next.pose = it->second;
  } else if (name == "clear") {
    next.keys.clear();
  } else if (name == "fps") {
    const double f = number_field(op, "fps", "keys fps");
    if (f < 1 || f > 240) throw InvalidArgument("keys fps: 'fps' must be in [1, 240]");
    next.fps = f;
  } else {
    throw InvalidArgument("unknown keyframe operation '" + name + "' (set, delete, goto, clear, fps)");
  }
  s.commit(std::move(next), merge_key(op));
  return s.state_json();
}

json EditSession::undo() {
  std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->step(impl_->undo, impl_->redo, "undo");
  return impl_->state_json();
}

json EditSession::redo() {
  std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->step(impl_->redo, impl_->undo, "redo");
  return impl_->state_json();
}

std::string EditSession::mesh(const std::string& which, std::optional<double> time) {
  Impl& s = *impl_;
  std::lock_guard<std::mutex> lock(s.mu);
  std::string key = which;
  if (which == "frame") {
    if (!time) throw InvalidArgument("mesh frame: give the time");
    key += "@" + std::to_string(s.frame_at(*time));
  }
  auto it = s.meshes.find(key);
  if (it != s.meshes.end() && (which == "object" || it->second.first == s.version)) return it->second.second;
  std::string bytes;
  if (which == "object") bytes = encode_mesh(mask_surface(s.object(), s.opt.mesh));
  else if (which == "rest") bytes = encode_mesh(mask_surface(s.rest_mask, s.opt.mesh));
  else if (which == "posed") bytes = encode_mesh(mask_surface(s.posed_regrowth(), s.opt.mesh));
  else if (which == "frame") {
    const SkeletonTree t = frame_tree(*s.rig, s.clip, s.frame_at(*time), s.opt.pose);
    bytes = encode_mesh(mask_surface(reconstruct(t, s.regrow_options()), s.opt.mesh));
  } else {
    throw InvalidArgument("which mesh: object, rest, posed or frame, not '" + which + "'");
  }
  if (which == "frame")  // keep the frames of this version only
    for (auto m = s.meshes.begin(); m != s.meshes.end();)
      m = m->first.starts_with("frame@") && m->second.first != s.version ? s.meshes.erase(m) : std::next(m);
  s.meshes[key] = {s.version, bytes};
  return bytes;
}

fs::path EditSession::output_path(const std::string& name) const { return inside_folder(impl_->opt.out_dir, name); }

json EditSession::save(const json& req) {
  Impl& s = *impl_;
  if (!req.is_object()) throw InvalidArgument("expected a JSON object");
  const std::string what = req.value("what", "");
  if (!req.contains("file") || !req["file"].is_string()) throw InvalidArgument("save: 'file' must be a name");
  const fs::path path = output_path(req["file"].get<std::string>());
  if (path.extension() != ".json") throw InvalidArgument("save: a pose or animation is a .json file");
  json doc;
  {
    std::lock_guard<std::mutex> lock(s.mu);
    if (what == "pose") doc = s.cur.pose;
    else if (what == "animation") {
      if (s.cur.keys.empty()) throw InvalidArgument("save animation: there is no keyframe yet (set one first)");
      doc = s.animation_doc(s.cur);
    } else {
      throw InvalidArgument("save: 'what' is pose or animation");
    }
  }
  const std::string text = doc.dump(1) + "\n";
  write_text_file(path, text);
  return {{"path", path.string()}, {"bytes", text.size()}};
}

// A BVH or glTF clip in the output folder, written for this rig, or a BVH of another skeleton
// (retargeted by its joints' names, as voxrig animate does): one key a frame, each bone's rotation as a
// rotation of its limb about its head joint, the root's turn and translation.
json EditSession::load_clip_keys(const fs::path& path) {
  Impl& s = *impl_;
  std::lock_guard<std::mutex> lock(s.mu);
  ClipSource how;
  const ImportedClip ic = load_clip(path, s.rest, s.opt.pose.tolerance, 0, std::nullopt, &how);
  const Armature& arm = ic.rig.armature;
  EditSnapshot next = s.cur;
  next.keys.clear();
  for (int f = 0; f < ic.clip.frames(); ++f) {
    json rotations = json::array();
    for (std::size_t j = 0; j < arm.joints.size(); ++j) {
      const Eigen::Quaterniond& q = ic.clip.local[std::size_t(f)][j];
      if (q.angularDistance(Eigen::Quaterniond::Identity()) < 1e-9) continue;
      json r = {{"joint", arm.joints[j].parent < 0 ? arm.joints[j].name : arm.joints[std::size_t(arm.joints[j].parent)].name},
                {"quaternion", {q.w(), q.x(), q.y(), q.z()}}};
      if (arm.joints[j].parent >= 0) r["child"] = arm.joints[j].name;
      rotations.push_back(r);
    }
    const Vec3& t = ic.clip.root[std::size_t(f)];
    json pose = {{"rotations", rotations}, {"root_translation", {t.x(), t.y(), t.z()}}};
    next.keys.emplace_back(f / ic.clip.fps, pose);
  }
  next.fps = ic.clip.fps;
  if (!next.keys.empty()) next.pose = next.keys.front().second;
  s.commit(std::move(next), "");
  json out = s.state_json();
  if (how.retargeted) {
    json mapped = json::object();
    for (const auto& [a, b] : how.mapped) mapped[a] = b;
    out["retarget"] = {{"map", how.map}, {"mapped", mapped}, {"skipped", how.skipped}};
  }
  return out;
}

json EditSession::load(const json& req) {
  Impl& s = *impl_;
  if (!req.is_object()) throw InvalidArgument("expected a JSON object");
  const std::string what = req.value("what", "");
  if (!req.contains("file") || !req["file"].is_string()) throw InvalidArgument("load: 'file' must be a name");
  const fs::path path = output_path(req["file"].get<std::string>());
  if (what == "animation" && (path.extension() == ".bvh" || path.extension() == ".glb" || path.extension() == ".gltf"))
    return load_clip_keys(path);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("'" + path.string() + "': cannot be read");
  std::ostringstream buf;
  buf << in.rdbuf();
  json doc;
  try {
    doc = json_util::parse_depth_limited(buf.str());
  } catch (const json_util::TooDeep& e) {
    throw InvalidData("'" + path.string() + "': not valid JSON: " + e.what());
  } catch (const json::exception&) {
    throw InvalidData("'" + path.string() + "': not valid JSON");
  }
  std::lock_guard<std::mutex> lock(s.mu);
  EditSnapshot next = s.cur;
  if (what == "pose") {
    (void)parse_pose(doc, path.string());  // errors name the file
    (void)s.checked_pose(doc);
    next.pose = doc;
  } else if (what == "animation") {
    // Inline poses only (a pose named by file could be any file), their label maps in the folder.
    if (doc.is_object() && doc.contains("keyframes") && doc["keyframes"].is_array())
      for (json& k : doc["keyframes"])
        if (k.is_object() && k.contains("pose")) {
          if (!k["pose"].is_object())
            throw InvalidData("'" + path.string() + "': the editor reads keyframes with inline poses");
          k["pose"] = confined_pose(k["pose"], s.opt.out_dir);
        }
    const Animation a = parse_animation(doc, path.string(), path.parent_path());
    (void)make_rig(s.rest, a, s.opt.pose.tolerance);
    next.keys.clear();
    for (const auto& k : doc["keyframes"]) {
      json p = k.contains("pose") ? k["pose"] : json::object();
      if (!p.is_object()) throw InvalidData("'" + path.string() + "': the editor reads keyframes with inline poses");
      next.keys.emplace_back(k["time"].get<double>(), p);
    }
    next.fps = a.fps;
    if (!next.keys.empty()) next.pose = next.keys.front().second;
  } else {
    throw InvalidArgument("load: 'what' is pose or animation");
  }
  s.commit(std::move(next), "");
  return s.state_json();
}

json EditSession::start_export(const json& req) {
  Impl& s = *impl_;
  if (!req.is_object()) throw InvalidArgument("expected a JSON object");
  const std::string format = req.value("format", "");
  static const std::vector<std::string> formats{"bvh", "glb", "vdb", "nrrd", "nii", "mp4", "gif"};
  if (std::find(formats.begin(), formats.end(), format) == formats.end())
    throw InvalidArgument("export: 'format' is one of bvh, glb, vdb, nrrd, nii, mp4, gif");
  if (!req.contains("file") || !req["file"].is_string()) throw InvalidArgument("export: 'file' must be a name");
  const fs::path path = output_path(req["file"].get<std::string>());
  const bool folder = format == "vdb" || format == "nrrd" || format == "nii";
  if (!folder && path.extension() != "." + format)
    throw InvalidArgument("export: a " + format + " file is named *." + format);
  if (format == "mp4" || format == "gif")
    require_ffmpeg();
  // The parent must exist and be writable now, so the page hears at once.
  std::error_code ec;
  const fs::path parent = folder ? path.parent_path() : path.parent_path();
  if (!fs::is_directory(parent, ec)) throw IoError("export: '" + parent.string() + "' is not a folder");
  if (::access(parent.c_str(), W_OK) != 0) throw IoError("export: '" + parent.string() + "' is not writable");
  std::lock_guard<std::mutex> lock(s.mu);
  s.animation();
  auto job = std::make_shared<Job>();
  job->id = s.next_job++;
  job->format = format;
  job->output = path.string();
  Rig rig = *s.rig;
  Clip clip = s.clip;
  const PoseOptions po = s.opt.pose;
  job->thread = std::thread([job, rig = std::move(rig), clip = std::move(clip), po, path, format, folder] {
    JobProgress progress(*job);
    try {
      if (format == "bvh") write_bvh(path, rig, clip);
      else if (format == "glb") write_gltf(path, rig, clip);
      else {
        // The frames (a folder) or the video, through the pipeline's animation path.
        AnimateOptions ao;
        ao.pose = po;
        if (folder) {
          ao.format = format;
          animate_to_files(rig, clip, path, ao, progress);
        } else {
          ao.video = path;
          ao.render.width = 640, ao.render.height = 480;
          ao.render.fit = Fit::grid;  // one camera for every frame
          animate_to_video(rig, clip, ao, progress);
        }
      }
      std::lock_guard<std::mutex> l(job->mu);
      job->state = "done", job->stage = "done", job->fraction = 1;
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> l(job->mu);
      job->state = "failed", job->error = e.what();
    }
  });
  s.jobs[job->id] = job;
  return job->to_json();
}

json EditSession::job(int id) const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  auto it = impl_->jobs.find(id);
  if (it == impl_->jobs.end()) throw InvalidArgument("job " + std::to_string(id) + " does not exist");
  return it->second->to_json();
}

}  // namespace voxrig
