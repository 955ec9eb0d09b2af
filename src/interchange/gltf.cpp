// glTF 2.0 through tinygltf (Debian's libtinygltf).
#include <tiny_gltf.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>

#include "voxrig/core/atomic_file.hpp"
#include "voxrig/core/error.hpp"
#include "common.hpp"
#include "voxrig/interchange/gltf.hpp"

namespace voxrig {

using Eigen::Matrix3d;
using Eigen::Matrix4d;
using Eigen::Quaterniond;

namespace {

constexpr double kScale = 0.001;  // mm -> m

using interchange::axes;
using interchange::joint_head;

Vec3 to_gltf(const Vec3& w) { return kScale * (axes() * w); }

struct Writer {
  tinygltf::Model m;
  std::vector<unsigned char>& data() { return m.buffers[0].data; }
  // Appends raw bytes as a buffer view (4-byte aligned); returns the view index.
  int view(const void* p, std::size_t n, int target = 0) {
    auto& d = data();
    while (d.size() % 4) d.push_back(0);
    tinygltf::BufferView v;
    v.buffer = 0;
    v.byteOffset = d.size();
    v.byteLength = n;
    if (target) v.target = target;
    d.insert(d.end(), static_cast<const unsigned char*>(p), static_cast<const unsigned char*>(p) + n);
    m.bufferViews.push_back(v);
    return int(m.bufferViews.size()) - 1;
  }
  int accessor(int view, int comp, int type, std::size_t count, std::vector<double> mn = {}, std::vector<double> mx = {}) {
    tinygltf::Accessor a;
    a.bufferView = view;
    a.componentType = comp;
    a.type = type;
    a.count = count;
    a.minValues = std::move(mn);
    a.maxValues = std::move(mx);
    m.accessors.push_back(a);
    return int(m.accessors.size()) - 1;
  }
};

}  // namespace

namespace {

// The joint nodes: translation = head - parent's head (glTF axes, metres).
void add_joint_nodes(Writer& w, const Rig& r) {
  const Armature& arm = r.armature;
  const std::size_t J = arm.joints.size();
  const auto ch = arm.child_joints();
  const std::vector<std::string> names = interchange::bone_names(arm);  // Rigify's for a template rig
  for (std::size_t j = 0; j < J; ++j) {
    tinygltf::Node n;
    n.name = names[j];
    const Vec3 head = joint_head(r, int(j));
    const Vec3 t = j == 0 ? to_gltf(head) : to_gltf(head) - to_gltf(joint_head(r, arm.joints[j].parent));
    n.translation = {t.x(), t.y(), t.z()};
    for (int c : ch[j]) n.children.push_back(c);
    w.m.nodes.push_back(n);
  }
}

// The proxy mesh: one triangle per bone from its head to its tail (the root: a small one), each
// weighted 1 to its bone, so that importers keep the skin.
void add_proxy_mesh(Writer& w, const Rig& r) {
  const Armature& arm = r.armature;
  const std::size_t J = arm.joints.size();
  std::vector<float> pos;
  std::vector<std::uint16_t> joints;
  std::vector<float> weights;
  std::vector<std::uint32_t> idx;
  const double s = std::min({r.tree.grid.spacing[0], r.tree.grid.spacing[1], r.tree.grid.spacing[2]});
  for (std::size_t j = 0; j < J; ++j) {
    const Vec3 head = joint_head(r, int(j));
    Vec3 tail = rest_world(r.tree, arm.joints[j].node);
    const double rad = std::max(0.5 * s, r.tree.nodes[std::size_t(arm.joints[j].node)].dt * r.tree.metric.unit_mm(r.tree.grid) * 0.5);
    if ((tail - head).norm() < 1e-9) tail = head + Vec3(0, 0, rad);
    const Vec3 d = (tail - head).normalized();
    Vec3 side = d.cross(Vec3::UnitZ());
    if (side.norm() < 1e-6) side = d.cross(Vec3::UnitX());
    side = side.normalized() * rad;
    for (const Vec3& p : {Vec3(head + side), Vec3(head - side), tail}) {
      const Vec3 g = to_gltf(p);
      pos.insert(pos.end(), {float(g.x()), float(g.y()), float(g.z())});
      joints.insert(joints.end(), {std::uint16_t(j), 0, 0, 0});
      weights.insert(weights.end(), {1.0f, 0.0f, 0.0f, 0.0f});
      idx.push_back(std::uint32_t(idx.size()));
    }
  }
  std::vector<double> mn(3, 1e300), mx(3, -1e300);
  for (std::size_t i = 0; i < pos.size(); ++i) mn[i % 3] = std::min(mn[i % 3], double(pos[i])), mx[i % 3] = std::max(mx[i % 3], double(pos[i]));
  const int a_pos = w.accessor(w.view(pos.data(), pos.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER), TINYGLTF_COMPONENT_TYPE_FLOAT,
                               TINYGLTF_TYPE_VEC3, pos.size() / 3, mn, mx);
  const int a_j = w.accessor(w.view(joints.data(), joints.size() * 2, TINYGLTF_TARGET_ARRAY_BUFFER),
                             TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, TINYGLTF_TYPE_VEC4, joints.size() / 4);
  const int a_w = w.accessor(w.view(weights.data(), weights.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER),
                             TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC4, weights.size() / 4);
  const int a_i = w.accessor(w.view(idx.data(), idx.size() * 4, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER),
                             TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR, idx.size(),
                             {0.0}, {double(idx.size() - 1)});
  tinygltf::Primitive prim;
  prim.attributes = {{"POSITION", a_pos}, {"JOINTS_0", a_j}, {"WEIGHTS_0", a_w}};
  prim.indices = a_i;
  prim.mode = TINYGLTF_MODE_TRIANGLES;
  tinygltf::Material mat;
  mat.name = "voxrig-proxy";
  mat.pbrMetallicRoughness.baseColorFactor = {0.86, 0.63, 0.40, 1.0};
  w.m.materials.push_back(mat);
  prim.material = 0;
  tinygltf::Mesh mesh;
  mesh.name = "voxrig-proxy";
  mesh.primitives.push_back(prim);
  w.m.meshes.push_back(mesh);
}

// The skin with its inverse bind matrices (rest globals are translations), and the mesh's node.
void add_skin(Writer& w, const Rig& r) {
  const std::size_t J = r.armature.joints.size();
  std::vector<float> ibm;
  for (std::size_t j = 0; j < J; ++j) {
    const Vec3 g = to_gltf(joint_head(r, int(j)));
    Matrix4d M = Matrix4d::Identity();
    M.block<3, 1>(0, 3) = -g;
    for (int c = 0; c < 4; ++c)
      for (int rr = 0; rr < 4; ++rr) ibm.push_back(float(M(rr, c)));  // column-major
  }
  tinygltf::Skin skin;
  skin.name = "voxrig-armature";
  for (std::size_t j = 0; j < J; ++j) skin.joints.push_back(int(j));
  skin.skeleton = 0;
  skin.inverseBindMatrices = w.accessor(w.view(ibm.data(), ibm.size() * 4), TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_MAT4, J);
  w.m.skins.push_back(skin);
  tinygltf::Node mesh_node;
  mesh_node.name = "voxrig-proxy";
  mesh_node.mesh = 0;
  mesh_node.skin = 0;
  w.m.nodes.push_back(mesh_node);
}

// The animation: a rotation channel per joint and the root's translation, one key per frame.
void add_animation(Writer& w, const Rig& r, const Clip& clip) {
  const std::size_t J = r.armature.joints.size();
  std::vector<float> times;
  for (int f = 0; f < clip.frames(); ++f) times.push_back(float(f / clip.fps));
  const int a_t = w.accessor(w.view(times.data(), times.size() * 4), TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_SCALAR,
                             times.size(), {times.front()}, {times.back()});
  tinygltf::Animation an;
  an.name = "voxrig";
  const std::string interp = clip.interpolation == Interpolation::step ? "STEP" : "LINEAR";
  const Matrix3d C = axes();
  // One sampler and channel per animated property, one key per frame.
  auto add_channel = [&](int node, const char* target, const std::vector<float>& values, int type) {
    const std::size_t comps = type == TINYGLTF_TYPE_VEC4 ? 4 : 3;
    tinygltf::AnimationSampler smp;
    smp.input = a_t;
    smp.output = w.accessor(w.view(values.data(), values.size() * 4), TINYGLTF_COMPONENT_TYPE_FLOAT, type,
                            values.size() / comps);
    smp.interpolation = interp;
    an.samplers.push_back(smp);
    tinygltf::AnimationChannel c;
    c.sampler = int(an.samplers.size()) - 1;
    c.target_node = node;
    c.target_path = target;
    an.channels.push_back(c);
  };
  for (std::size_t j = 0; j < J; ++j) {
    std::vector<float> q;
    for (int f = 0; f < clip.frames(); ++f) {
      Quaterniond g(C * clip.local[std::size_t(f)][j].toRotationMatrix() * C.transpose());
      g.normalize();
      q.insert(q.end(), {float(g.x()), float(g.y()), float(g.z()), float(g.w())});
    }
    add_channel(int(j), "rotation", q, TINYGLTF_TYPE_VEC4);
  }
  std::vector<float> tr;
  const Vec3 head = joint_head(r, 0);
  for (int f = 0; f < clip.frames(); ++f) {
    const Vec3 g = to_gltf(head + clip.root[std::size_t(f)]);
    tr.insert(tr.end(), {float(g.x()), float(g.y()), float(g.z())});
  }
  add_channel(0, "translation", tr, TINYGLTF_TYPE_VEC3);
  w.m.animations.push_back(an);
}

}  // namespace

void write_gltf(const std::filesystem::path& path, const Rig& r, const Clip& clip) {
  const Armature& arm = r.armature;
  for (std::size_t j = 1; j < arm.joints.size(); ++j)
    if (arm.joints[j].parent < 0) throw InvalidData("the tree is a forest (threshold culling): export needs a single tree");
  const std::size_t J = arm.joints.size();
  Writer w;
  w.m.asset.version = "2.0";
  w.m.asset.generator = "voxrig";
  w.m.buffers.emplace_back();
  add_joint_nodes(w, r);
  add_proxy_mesh(w, r);
  add_skin(w, r);
  add_animation(w, r, clip);
  w.m.buffers[0].name = "voxrig";
  tinygltf::Scene scene;
  scene.name = "voxrig";
  scene.nodes = {0, int(J)};
  w.m.scenes.push_back(scene);
  w.m.defaultScene = 0;

  std::string ext = path.extension().string();
  const bool binary = ext != ".gltf";
  AtomicOutput out(path);
  tinygltf::TinyGLTF io;
  if (!io.WriteGltfSceneToFile(&w.m, out.path().string(), true, true, !binary, binary))
    throw IoError("cannot write '" + path.string() + "'");
  out.commit();
}

void write_camera_gltf(const std::filesystem::path& path, const Centerline& line, double fov_deg, double aspect,
                       double fps) {
  if (line.samples.empty()) throw InvalidArgument("the camera path has no samples");
  if (!(fov_deg > 0 && fov_deg < 180) || !(aspect > 0) || !(fps > 0)) throw InvalidArgument("camera: bad field of view, aspect or frame rate");
  const Matrix3d C = axes();
  Writer w;
  w.m.asset.version = "2.0";
  w.m.asset.generator = "voxrig";
  w.m.buffers.emplace_back();
  tinygltf::Camera cam;
  cam.type = "perspective";
  cam.name = "endoscope";
  cam.perspective.yfov = fov_deg * M_PI / 180;
  cam.perspective.aspectRatio = aspect;
  cam.perspective.znear = 1e-4;  // 0.1 mm
  cam.perspective.zfar = 10;
  w.m.cameras.push_back(cam);
  std::vector<float> times, tr, rot, strip;
  for (std::size_t i = 0; i < line.samples.size(); ++i) {
    const PathSample& s = line.samples[i];
    times.push_back(float(double(i) / fps));
    const Vec3 g = to_gltf(s.world);
    tr.insert(tr.end(), {float(g.x()), float(g.y()), float(g.z())});
    strip.insert(strip.end(), {float(g.x()), float(g.y()), float(g.z())});
    // A glTF camera looks down its -Z with +Y up: its axes in world are (right, up, -forward).
    Matrix3d R;
    R.col(0) = s.forward.cross(s.up).normalized();
    R.col(1) = s.up;
    R.col(2) = -s.forward;
    Quaterniond q(C * R);
    q.normalize();
    rot.insert(rot.end(), {float(q.x()), float(q.y()), float(q.z()), float(q.w())});
  }
  tinygltf::Node cn;
  cn.name = "endoscope";
  cn.camera = 0;
  cn.translation = {tr[0], tr[1], tr[2]};
  cn.rotation = {rot[0], rot[1], rot[2], rot[3]};
  w.m.nodes.push_back(cn);
  // The path itself, as a line strip.
  std::vector<double> mn{1e300, 1e300, 1e300}, mx{-1e300, -1e300, -1e300};
  for (std::size_t i = 0; i < strip.size(); ++i) mn[i % 3] = std::min(mn[i % 3], double(strip[i])), mx[i % 3] = std::max(mx[i % 3], double(strip[i]));
  const int a_pos = w.accessor(w.view(strip.data(), strip.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER), TINYGLTF_COMPONENT_TYPE_FLOAT,
                               TINYGLTF_TYPE_VEC3, strip.size() / 3, mn, mx);
  tinygltf::Primitive prim;
  prim.attributes["POSITION"] = a_pos;
  prim.mode = TINYGLTF_MODE_LINE_STRIP;
  tinygltf::Mesh mesh;
  mesh.name = "centerline";
  mesh.primitives.push_back(prim);
  w.m.meshes.push_back(mesh);
  tinygltf::Node pn;
  pn.name = "centerline";
  pn.mesh = 0;
  w.m.nodes.push_back(pn);
  const int a_t = w.accessor(w.view(times.data(), times.size() * 4), TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_SCALAR,
                             times.size(), {times.front()}, {times.back()});
  tinygltf::Animation an;
  an.name = "fly-through";
  for (int k = 0; k < 2; ++k) {
    const auto& v = k == 0 ? tr : rot;
    tinygltf::AnimationSampler smp;
    smp.input = a_t;
    smp.output = w.accessor(w.view(v.data(), v.size() * 4), TINYGLTF_COMPONENT_TYPE_FLOAT, k == 0 ? TINYGLTF_TYPE_VEC3 : TINYGLTF_TYPE_VEC4,
                            times.size());
    smp.interpolation = "LINEAR";
    an.samplers.push_back(smp);
    tinygltf::AnimationChannel ch;
    ch.sampler = k;
    ch.target_node = 0;
    ch.target_path = k == 0 ? "translation" : "rotation";
    an.channels.push_back(ch);
  }
  w.m.animations.push_back(an);
  tinygltf::Scene scene;
  scene.name = "voxrig";
  scene.nodes = {0, 1};
  w.m.scenes.push_back(scene);
  w.m.defaultScene = 0;
  AtomicOutput out(path);
  tinygltf::TinyGLTF io;
  if (!io.WriteGltfSceneToFile(&w.m, out.path().string(), true, true, false, true))
    throw IoError("cannot write '" + path.string() + "'");
  out.commit();
}

namespace {

// Local TRS of a node at time t from the animation's channels (or its static values).
struct Trs {
  Vec3 t = Vec3::Zero();
  Quaterniond r = Quaterniond::Identity();
  Vec3 s = Vec3::Ones();
  Matrix4d matrix() const {
    Matrix4d m = Matrix4d::Identity();
    m.block<3, 3>(0, 0) = r.toRotationMatrix() * s.asDiagonal();
    m.block<3, 1>(0, 3) = t;
    return m;
  }
};

// The float data of an accessor, copied out (the buffer may be unaligned). Every index is
// checked against its array and every size product against overflow before it is used.
std::vector<float> accessor_floats(const tinygltf::Model& m, int idx, int type, const std::string& src) {
  const std::string what = src + ": accessors[" + std::to_string(idx) + "]";
  if (idx < 0 || std::size_t(idx) >= m.accessors.size()) throw InvalidData(what + " does not exist");
  const auto& a = m.accessors[std::size_t(idx)];
  if (a.componentType != TINYGLTF_COMPONENT_TYPE_FLOAT || a.type != type || a.sparse.isSparse)
    throw InvalidData(what + " is not a dense float accessor of the expected type");
  if (a.bufferView < 0 || std::size_t(a.bufferView) >= m.bufferViews.size())
    throw InvalidData(what + " names bufferView " + std::to_string(a.bufferView) + ", which does not exist");
  const auto& v = m.bufferViews[std::size_t(a.bufferView)];
  if (v.buffer < 0 || std::size_t(v.buffer) >= m.buffers.size())
    throw InvalidData(what + ": its bufferView names buffer " + std::to_string(v.buffer) + ", which does not exist");
  const auto& b = m.buffers[std::size_t(v.buffer)];
  const std::size_t comps = std::size_t(tinygltf::GetNumComponentsInType(std::uint32_t(type)));
  const std::size_t elem = comps * sizeof(float);
  const std::size_t stride = v.byteStride ? v.byteStride : elem;
  if (stride != elem) throw InvalidData(what + ": interleaved animation data is not supported");
  // count * stride and the offsets, each checked: a count near 2^64 must not wrap past the test.
  const std::size_t size = b.data.size();
  if (v.byteOffset > size || v.byteLength > size - v.byteOffset || a.byteOffset > v.byteLength)
    throw InvalidData(what + ": its bufferView runs past buffer " + std::to_string(v.buffer));
  const std::size_t room = v.byteLength - a.byteOffset;
  if (a.count > room / elem) throw InvalidData(what + " runs past its bufferView (" + std::to_string(a.count) + " elements)");
  std::vector<float> out(a.count * comps);
  if (!out.empty()) std::memcpy(out.data(), b.data.data() + v.byteOffset + a.byteOffset, out.size() * sizeof(float));
  return out;
}

// The whole file in memory, or one line that says why not.
tinygltf::Model load_model(const std::filesystem::path& path) {
  const std::string src = path.string();
  if (!std::filesystem::exists(path)) throw IoError("cannot open '" + src + "'");
  protect_input(path);
  tinygltf::Model m;
  tinygltf::TinyGLTF io;
  std::string err, warn;
  const bool ok = path.extension() == ".gltf" ? io.LoadASCIIFromFile(&m, &err, &warn, src)
                                               : io.LoadBinaryFromFile(&m, &err, &warn, src);
  if (!ok) {
    const auto nl = err.find('\n');
    throw InvalidData(src + ": not a readable glTF file" + (err.empty() ? "" : ": " + err.substr(0, nl)));
  }
  return m;
}

// Each node's parent (-1: a scene root). Refuses a child index out of range, a node with two
// parents and a cycle, so that every walk towards the root ends within nodes.size() steps.
std::vector<int> node_parents(const tinygltf::Model& m, const std::string& src) {
  const std::size_t N = m.nodes.size();
  std::vector<int> parent(N, -1);
  for (std::size_t i = 0; i < N; ++i)
    for (int c : m.nodes[i].children) {
      if (c < 0 || std::size_t(c) >= N) throw InvalidData(src + ": nodes[" + std::to_string(i) + "] has a child that does not exist");
      if (parent[std::size_t(c)] >= 0 || std::size_t(c) == i)
        throw InvalidData(src + ": nodes[" + std::to_string(c) + "] has more than one parent");
      parent[std::size_t(c)] = int(i);
    }
  // With one parent each, every walk towards the root either ends or revisits a node.
  std::vector<int> state(N, 0);  // 0 unseen, 1 on the current walk, 2 reaches a root
  for (std::size_t i = 0; i < N; ++i) {
    std::vector<std::size_t> walk;
    std::size_t k = i;
    while (state[k] == 0) {
      state[k] = 1;
      walk.push_back(k);
      if (parent[k] < 0) break;
      k = std::size_t(parent[k]);
    }
    // The walk stopped at a root (state 1, no parent), at a node known to reach one (state 2),
    // or at a node of this very walk: a cycle.
    if (state[k] == 1 && parent[k] >= 0)
      throw InvalidData(src + ": the node hierarchy has a cycle through nodes[" + std::to_string(k) + "]");
    for (std::size_t w : walk) state[w] = 2;
  }
  return parent;
}

// The static TRS of every node (a matrix is split into T, R, S).
std::vector<Trs> static_trs(const tinygltf::Model& m, const std::string& src) {
  std::vector<Trs> base(m.nodes.size());
  for (std::size_t i = 0; i < m.nodes.size(); ++i) {
    const auto& n = m.nodes[i];
    if (n.matrix.size() == 16) {
      Matrix4d M;
      for (int c = 0; c < 4; ++c)
        for (int r = 0; r < 4; ++r) M(r, c) = n.matrix[std::size_t(c * 4 + r)];
      base[i].t = M.block<3, 1>(0, 3);
      Matrix3d A = M.block<3, 3>(0, 0);
      base[i].s = Vec3(A.col(0).norm(), A.col(1).norm(), A.col(2).norm());
      for (int c = 0; c < 3; ++c) A.col(c) /= base[i].s[c];
      base[i].r = Quaterniond(A).normalized();
    } else {
      if (n.translation.size() == 3) base[i].t = Vec3(n.translation[0], n.translation[1], n.translation[2]);
      if (n.rotation.size() == 4) base[i].r = Quaterniond(n.rotation[3], n.rotation[0], n.rotation[1], n.rotation[2]).normalized();
      if (n.scale.size() == 3) base[i].s = Vec3(n.scale[0], n.scale[1], n.scale[2]);
    }
    if (!base[i].t.allFinite() || !base[i].r.coeffs().allFinite() || !base[i].s.allFinite())
      throw InvalidData(src + ": nodes[" + std::to_string(i) + "] has a transform that is not finite");
  }
  return base;
}

// The skin's joints: names and parent joints (the nearest ancestor node that is a joint).
struct SkinJoints {
  std::vector<int> gnode;  // glTF node of each joint
  std::vector<std::string> names;
  std::vector<int> parents;
};

SkinJoints skin_joints(const tinygltf::Model& m, const std::vector<int>& node_parent, const std::string& src) {
  if (m.skins.empty()) throw InvalidData(src + ": holds no skin (armature)");
  const tinygltf::Skin& skin = m.skins[0];
  SkinJoints s;
  std::map<int, int> joint_of_gnode;
  for (std::size_t j = 0; j < skin.joints.size(); ++j) {
    const int gn = skin.joints[j];
    if (gn < 0 || std::size_t(gn) >= m.nodes.size()) throw InvalidData(src + ": skin joint " + std::to_string(j) + " is no node");
    if (!joint_of_gnode.emplace(gn, int(j)).second) throw InvalidData(src + ": skin joint " + std::to_string(j) + " repeats a node");
    s.gnode.push_back(gn);
  }
  for (int gn : s.gnode) {
    s.names.push_back(m.nodes[std::size_t(gn)].name);
    int p = node_parent[std::size_t(gn)];
    while (p >= 0 && !joint_of_gnode.count(p)) p = node_parent[std::size_t(p)];  // ends: no cycles
    s.parents.push_back(p < 0 ? -1 : joint_of_gnode[p]);
  }
  return s;
}

// Inverse bind matrices (identity when the skin has none).
std::vector<Matrix4d> inverse_binds(const tinygltf::Model& m, std::size_t J, const std::string& src) {
  std::vector<Matrix4d> ibm(J, Matrix4d::Identity());
  const int acc = m.skins[0].inverseBindMatrices;
  if (acc < 0) return ibm;
  const std::vector<float> d = accessor_floats(m, acc, TINYGLTF_TYPE_MAT4, src);
  if (d.size() < J * 16) throw InvalidData(src + ": fewer inverse bind matrices than joints");
  for (std::size_t j = 0; j < J; ++j) {
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) ibm[j](r, c) = d[j * 16 + std::size_t(c) * 4 + std::size_t(r)];
    if (!ibm[j].allFinite()) throw InvalidData(src + ": skins[0].inverseBindMatrices[" + std::to_string(j) + "] is not finite");
  }
  return ibm;
}

// One animation channel, its key times and values copied out and checked.
struct Channel {
  int node;
  std::string path;
  std::string interp;
  std::vector<float> in;
  std::vector<float> out;
  int comps;
};

struct Channels {
  std::vector<Channel> list;
  double t_start = 1e300, t_end = 0, min_dt = 1e300;
};

Channels read_channels(const tinygltf::Model& m, const std::string& src) {
  Channels cs;
  if (m.animations.empty()) return cs;
  const auto& an = m.animations[0];
  for (const auto& c : an.channels) {
    if (c.sampler < 0 || std::size_t(c.sampler) >= an.samplers.size()) throw InvalidData(src + ": animation channel with a bad sampler");
    if (c.target_node < 0 || std::size_t(c.target_node) >= m.nodes.size()) continue;
    if (c.target_path != "rotation" && c.target_path != "translation" && c.target_path != "scale") continue;
    const auto& s = an.samplers[std::size_t(c.sampler)];
    Channel ch;
    ch.node = c.target_node;
    ch.path = c.target_path;
    ch.interp = s.interpolation.empty() ? "LINEAR" : s.interpolation;
    if (ch.interp != "LINEAR" && ch.interp != "STEP" && ch.interp != "CUBICSPLINE")
      throw InvalidData(src + ": animation interpolation '" + ch.interp + "' is not LINEAR, STEP or CUBICSPLINE");
    ch.comps = c.target_path == "rotation" ? 4 : 3;
    ch.in = accessor_floats(m, s.input, TINYGLTF_TYPE_SCALAR, src);
    ch.out = accessor_floats(m, s.output, ch.comps == 4 ? TINYGLTF_TYPE_VEC4 : TINYGLTF_TYPE_VEC3, src);
    const std::size_t per = ch.interp == "CUBICSPLINE" ? 3 : 1;
    const std::size_t n_in = ch.in.size(), n_out = ch.out.size() / std::size_t(ch.comps);
    if (n_in == 0 || n_out / per < n_in) throw InvalidData(src + ": animation sampler output is shorter than its input");
    for (std::size_t k = 0; k < n_in; ++k)
      if (!std::isfinite(ch.in[k])) throw InvalidData(src + ": animation key times are not finite");
    for (std::size_t k = 1; k < n_in; ++k) {
      if (!(ch.in[k] > ch.in[k - 1])) throw InvalidData(src + ": animation key times are not increasing");
      cs.min_dt = std::min(cs.min_dt, double(ch.in[k] - ch.in[k - 1]));
    }
    for (float x : ch.out)
      if (!std::isfinite(x))
        throw InvalidData(src + ": animations[0].channels[" + std::to_string(cs.list.size()) + "] (node '" +
                          m.nodes[std::size_t(ch.node)].name + "', " + ch.path + "): a value is not finite");
    cs.t_end = std::max(cs.t_end, double(ch.in.back()));
    cs.t_start = std::min(cs.t_start, double(ch.in.front()));
    cs.list.push_back(std::move(ch));
  }
  return cs;
}

// Applies every channel at `time` to the static TRS.
void sample_channels(const Channels& cs, double time, std::vector<Trs>& trs) {
  for (const Channel& ch : cs.list) {
    const std::size_t n_in = ch.in.size();
    std::size_t k = std::size_t(std::upper_bound(ch.in.begin(), ch.in.end(), float(time)) - ch.in.begin());
    k = k == 0 ? 0 : k - 1;
    while (k + 1 < n_in && ch.in[k + 1] <= time) ++k;  // float rounding of `time`
    double u = 0;
    std::size_t k1 = k;
    if (k + 1 < n_in && time > ch.in[k]) {
      k1 = k + 1;
      u = (time - ch.in[k]) / (ch.in[k1] - ch.in[k]);
    }
    if (ch.interp == "STEP") u = 0;
    const std::size_t per = ch.interp == "CUBICSPLINE" ? 3 : 1, off = ch.interp == "CUBICSPLINE" ? 1 : 0;
    const float* a = ch.out.data() + (k * per + off) * std::size_t(ch.comps);
    const float* b = ch.out.data() + (k1 * per + off) * std::size_t(ch.comps);
    Trs& x = trs[std::size_t(ch.node)];
    if (ch.path == "rotation") {
      Quaterniond qa(a[3], a[0], a[1], a[2]), qb(b[3], b[0], b[1], b[2]);
      if (qa.dot(qb) < 0) qb.coeffs() = -qb.coeffs();
      x.r = qa.normalized().slerp(u, qb.normalized()).normalized();
    } else {
      const Vec3 va(a[0], a[1], a[2]), vb(b[0], b[1], b[2]);
      (ch.path == "translation" ? x.t : x.s) = (1 - u) * va + u * vb;
    }
  }
}

// Global matrices of every node, parents first (iterative: no recursion on deep hierarchies).
std::vector<Matrix4d> global_matrices(const std::vector<int>& parent, const std::vector<Trs>& trs) {
  const std::size_t N = parent.size();
  std::vector<Matrix4d> global(N);
  std::vector<char> done(N, 0);
  std::vector<std::size_t> chain;
  for (std::size_t i = 0; i < N; ++i) {
    std::size_t k = i;
    while (!done[k]) {
      chain.push_back(k);
      if (parent[k] < 0) break;
      k = std::size_t(parent[k]);
    }
    while (!chain.empty()) {
      const std::size_t c = chain.back();
      chain.pop_back();
      if (done[c]) continue;
      global[c] = (parent[c] < 0 ? Matrix4d::Identity() : global[std::size_t(parent[c])]) * trs[c].matrix();
      done[c] = 1;
    }
  }
  return global;
}

}  // namespace

namespace {

// A glTF skin's animation, frame by frame: each joint's motion from its bind pose, in voxrig's
// world (mm, +z up). Both readers below sample it.
struct SkinMotion {
  SkinJoints sj;
  double fps = 24;
  std::vector<Matrix4d> bind;                   // [joint]: bind pose, world mm
  std::vector<std::vector<Matrix4d>> motion;    // [frame][joint]: rest world mm -> posed world mm
};

SkinMotion skin_motion(const std::filesystem::path& path, double fps) {
  const std::string src = path.string();
  const tinygltf::Model m = load_model(path);
  const std::vector<int> node_parent = node_parents(m, src);
  SkinMotion out;
  out.sj = skin_joints(m, node_parent, src);
  const std::size_t J = out.sj.gnode.size();
  const std::vector<Matrix4d> ibm = inverse_binds(m, J, src);
  const std::vector<Trs> base = static_trs(m, src);
  const Channels cs = read_channels(m, src);
  if (fps <= 0) fps = cs.min_dt < 1e300 ? std::clamp(std::round(1.0 / cs.min_dt), 1.0, 1000.0) : 24.0;
  double t_start = cs.t_start, t_end = cs.t_end;
  if (t_start > t_end) t_start = t_end = 0;  // no animation: the rest pose, one frame
  // Frames run from the first key (Blender starts at frame 1, t = 1/fps) to the last.
  const double span = (t_end - t_start) * fps;
  if (!(span < 100000)) throw InvalidData(src + ": more than 100000 frames");
  const int frames = int(std::lround(span)) + 1;
  out.fps = fps;
  Matrix4d A = Matrix4d::Identity();  // world mm -> glTF m
  A.block<3, 3>(0, 0) = kScale * axes();
  const Matrix4d Ainv = A.inverse();
  for (std::size_t j = 0; j < J; ++j) {
    out.bind.push_back(Ainv * ibm[j].inverse() * A);
    if (!out.bind.back().allFinite()) throw InvalidData(src + ": joint '" + out.sj.names[j] + "' has an inverse bind matrix that cannot be inverted");
  }
  for (int f = 0; f < frames; ++f) {
    std::vector<Trs> trs = base;
    sample_channels(cs, t_start + f / fps, trs);
    const std::vector<Matrix4d> global = global_matrices(node_parent, trs);
    std::vector<Matrix4d> D(J);
    for (std::size_t j = 0; j < J; ++j) {
      D[j] = Ainv * global[std::size_t(out.sj.gnode[j])] * ibm[j] * A;
      if (!D[j].allFinite()) throw InvalidData(src + ": joint '" + out.sj.names[j] + "' has a transform that is not finite");
    }
    out.motion.push_back(std::move(D));
  }
  return out;
}

Matrix3d nearest_rotation(const Matrix3d& M, const std::string& src, const std::string& joint) {
  Eigen::JacobiSVD<Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Matrix3d R = svd.matrixU() * svd.matrixV().transpose();
  if (R.determinant() < 0) throw InvalidData(src + ": joint '" + joint + "' is mirrored");
  return R;
}

}  // namespace

ImportedClip read_gltf(const std::filesystem::path& path, const SkeletonTree& rest, double fps) {
  const std::string src = path.string();
  const SkinMotion sm = skin_motion(path, fps);
  const std::size_t J = sm.sj.gnode.size();
  ImportedClip out;
  std::vector<int> joint_index;
  if (auto named = interchange::rig_named_by(rest, sm.sj.names, sm.sj.parents, joint_index)) {
    out.rig = std::move(*named);  // a rig's own names, or its bones' Rigify names
  } else {
    out.rig = rig_for_joint_names(rest, sm.sj.names, sm.sj.parents, src);
    joint_index.resize(J);
    for (std::size_t j = 0; j < J; ++j) joint_index[j] = out.rig.armature.find(sm.sj.names[j]);
  }
  const Armature& arm = out.rig.armature;
  out.clip.fps = sm.fps;
  for (const std::vector<Matrix4d>& D : sm.motion) {
    BoneTransforms T(arm.joints.size(), Eigen::Isometry3d::Identity());
    for (std::size_t j = 0; j < J; ++j) {
      Eigen::Isometry3d iso = Eigen::Isometry3d::Identity();
      iso.linear() = nearest_rotation(D[j].block<3, 3>(0, 0), src, sm.sj.names[j]);
      iso.translation() = D[j].block<3, 1>(0, 3);
      T[std::size_t(joint_index[j])] = iso;
    }
    std::vector<Quaterniond> local;
    Vec3 root_t;
    local_from_transforms(rest, arm, T, local, root_t);
    out.clip.local.push_back(std::move(local));
    out.clip.root.push_back(root_t);
  }
  return out;
}

SourceClip read_gltf_clip(const std::filesystem::path& path, double fps) {
  const std::string src = path.string();
  const SkinMotion sm = skin_motion(path, fps);
  const std::size_t J = sm.sj.gnode.size();
  // Parents first, as a BVH lists them.
  std::vector<int> order, placed(J, 0);
  while (order.size() < J) {
    const std::size_t before = order.size();
    for (std::size_t j = 0; j < J; ++j)
      if (!placed[j] && (sm.sj.parents[j] < 0 || placed[std::size_t(sm.sj.parents[j])])) {
        placed[j] = 1;
        order.push_back(int(j));
      }
    if (order.size() == before) throw InvalidData(src + ": the skin's joints form a cycle");
  }
  std::vector<int> new_index(J);
  for (std::size_t k = 0; k < J; ++k) new_index[std::size_t(order[k])] = int(k);
  SourceClip c;
  c.source = src;
  c.fps = sm.fps;
  for (const int j : order) {
    c.names.push_back(sm.sj.names[std::size_t(j)]);
    const int p = sm.sj.parents[std::size_t(j)];
    c.parents.push_back(p < 0 ? -1 : new_index[std::size_t(p)]);
    c.rest.push_back(sm.bind[std::size_t(j)].block<3, 1>(0, 3));
    c.end_sites.emplace_back(std::nullopt);
  }
  for (const std::vector<Matrix4d>& D : sm.motion) {
    std::vector<Quaterniond> g;
    for (const int j : order)
      g.emplace_back(Quaterniond(nearest_rotation(D[std::size_t(j)].block<3, 3>(0, 0), src, sm.sj.names[std::size_t(j)])).normalized());
    c.global.push_back(std::move(g));
    const Matrix4d& R = D[std::size_t(order[0])];
    c.root.push_back(R.block<3, 3>(0, 0) * c.rest[0] + R.block<3, 1>(0, 3));
  }
  return c;
}

}  // namespace voxrig
