#include "voxrig/tree/tree_io.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>
#include <string_view>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "voxrig/core/atomic_file.hpp"
#include "voxrig/core/error.hpp"
#include "../core/json_util.hpp"

namespace voxrig {

using nlohmann::json;

json rig_to_json(const TreeRig& r) {
  json joints = json::array();
  for (const RigJoint& jt : r.joints)
    joints.push_back({{"name", jt.name},
                      {"kind", jt.kind},
                      {"node", jt.node},
                      {"parent", jt.parent < 0 ? json(nullptr) : json(r.joints[std::size_t(jt.parent)].name)},
                      {"significance", jt.significance},
                      {"limits", {{"cone", jt.limits.cone}, {"twist", {jt.limits.twist_min, jt.limits.twist_max}}}}});
  return {{"format", "voxrig-rig"},
          {"significance", r.significance},
          {"bones", r.bones},
          {"bend", r.bend},
          {"blend", r.blend},
          {"cuts", r.cuts},
          {"joints", joints}};
}

namespace {
json header_to_json(const SkeletonTree& t) {
  json j;
  j["format"] = "voxrig-skeleton-tree";
  j["version"] = 1;
  const Geometry& g = t.grid;
  j["grid"] = {{"dims", g.dims}, {"spacing", g.spacing}, {"origin", g.origin},
               {"direction", g.direction}};
  j["metric"] = t.metric.name();
  j["dt_unit"] = t.metric.dt_unit();
  j["dt_unit_mm"] = t.metric.unit_mm(t.grid);
  if (t.metric.kind == MetricKind::chamfer && !t.metric.weights.is345())
    j["chamfer_weights"] = t.metric.weights.octant_weights();
  j["thinness"] = t.thinness;
  j["alpha"] = t.alpha;
  j["lossless"] = t.lossless;
  j["cull_distance"] = t.cull_distance ? json(*t.cull_distance) : json(nullptr);
  j["root"] = t.root;
  j["roots"] = t.roots;
  j["components"] = t.components();
  j["total_weight"] = t.total_weight;
  j["object_voxels"] = t.object_voxels;
  if (t.rig) j["rig"] = rig_to_json(*t.rig);
  return j;
}
}  // namespace

json tree_to_json(const SkeletonTree& t) {
  json j = header_to_json(t);
  const Geometry& g = t.grid;
  json nodes = json::array();
  for (std::size_t i = 0; i < t.nodes.size(); ++i) {
    const TreeNode& n = t.nodes[i];
    const Vec3 w = g.index_to_world(n.position);
    json nj = {{"id", i},
               {"voxel", n.voxel},
               {"position", {n.position.x(), n.position.y(), n.position.z()}},
               {"world", {w.x(), w.y(), w.z()}},
               {"parent", n.parent}};
    if (n.dt == std::floor(n.dt) && std::abs(n.dt) < 1e9)
      nj["dt"] = static_cast<long long>(n.dt);
    else
      nj["dt"] = n.dt;
    if (n.cmb) nj["cmb"] = true;
    if (n.bridge) nj["bridge"] = true;
    if (n.rotation.w() != 1 || n.rotation.x() != 0 || n.rotation.y() != 0 || n.rotation.z() != 0)
      nj["rotation"] = {n.rotation.w(), n.rotation.x(), n.rotation.y(), n.rotation.z()};
    nodes.push_back(std::move(nj));
  }
  j["nodes"] = std::move(nodes);
  return j;
}

using namespace json_util;

namespace {

// The grid, metric and skeleton options.
void provenance_fields(const json& j, const std::string& src, Provenance& t) {
  const json& g = field(j, "grid", src, "");
  const auto dims = numbers<3>(field(g, "dims", src, "grid"), src, "grid.dims");
  for (int a = 0; a < 3; ++a) {
    if (dims[a] != std::floor(dims[a]) || dims[a] < 1 || dims[a] > 1e6)
      bad(src, "grid.dims", "dimensions must be positive integers");
    t.grid.dims[a] = int(dims[a]);
  }
  t.grid.spacing = numbers<3>(field(g, "spacing", src, "grid"), src, "grid.spacing");
  t.grid.origin = numbers<3>(field(g, "origin", src, "grid"), src, "grid.origin");
  t.grid.direction = numbers<9>(field(g, "direction", src, "grid"), src, "grid.direction");
  try {
    t.grid.validate();
  } catch (const InvalidData& e) {
    bad(src, "grid", e.what());
  }
  const json& metric = field(j, "metric", src, "");
  if (!metric.is_string()) bad(src, "metric", "expected a string");
  const std::string mname = metric.get<std::string>();
  if (mname == "chamfer345") {
    t.metric = Metric::chamfer345();  // also every tree written before other metrics existed
  } else if (mname == "euclidean") {
    t.metric = Metric::for_grid(MetricKind::euclidean, t.grid);
  } else if (mname == "chamfer") {
    t.metric = Metric::for_grid(MetricKind::chamfer, t.grid);
    if (auto it = j.find("chamfer_weights"); it != j.end()) {
      const auto w = numbers<7>(*it, src, "chamfer_weights");
      std::array<int, 7> o{};
      for (int k = 0; k < 7; ++k) {
        if (w[std::size_t(k)] != std::floor(w[std::size_t(k)]) || w[std::size_t(k)] < 1 || w[std::size_t(k)] > 4000)
          bad(src, "chamfer_weights", "weights must be integers in [1, 4000]");
        o[std::size_t(k)] = int(w[std::size_t(k)]);
      }
      t.metric.weights = ChamferWeights::from_octant_weights(o);
    }
  } else {
    bad(src, "metric", "unknown metric '" + mname + "' (chamfer345, chamfer or euclidean)");
  }
  if (auto it = j.find("dt_unit"); it != j.end() && (!it->is_string() || it->get<std::string>() != t.metric.dt_unit()))
    bad(src, "dt_unit", "must be \"" + t.metric.dt_unit() + "\" for metric " + mname);
  t.thinness = number(field(j, "thinness", src, ""), src, "thinness");
  if (t.thinness < 0 || t.thinness >= t.metric.max_thinness())
    bad(src, "thinness", "outside [0, " + std::to_string(t.metric.max_thinness()) + ") for metric " + t.metric.name());
  t.alpha = number(field(j, "alpha", src, ""), src, "alpha");
  if (t.alpha < 0 || t.alpha > 1) bad(src, "alpha", "outside [0, 1]");
  // Optional fields: absent is fine, a wrong type is an error (never silently ignored).
  if (auto it = j.find("lossless"); it != j.end()) t.lossless = boolean(*it, src, "lossless");
  if (auto it = j.find("cull_distance"); it != j.end() && !it->is_null()) {
    t.cull_distance = number(*it, src, "cull_distance");
    if (*t.cull_distance <= 0) bad(src, "cull_distance", "must be a positive length");
  }
  if (auto it = j.find("object_voxels"); it != j.end()) {
    const long long n = integer(*it, src, "object_voxels");
    if (n < 0) bad(src, "object_voxels", "cannot be negative");
    t.object_voxels = std::size_t(n);
  }
}

// Everything but the nodes.
void header_from_json(const json& j, const std::string& src, SkeletonTree& t) {
  if (!j.is_object()) bad(src, "top level", "expected a JSON object");
  const json& fmt = field(j, "format", src, "");
  if (!fmt.is_string() || fmt.get<std::string>() != "voxrig-skeleton-tree")
    bad(src, "format", "not a voxrig skeleton tree (expected \"voxrig-skeleton-tree\")");
  if (integer(field(j, "version", src, ""), src, "version") != 1)
    bad(src, "version", "unsupported version (this voxrig reads version 1)");
  provenance_fields(j, src, t);
}

JointLimits limits_from_json(const json& l, const std::string& src, const std::string& w) {
  JointLimits lim;
  if (!l.is_object()) bad(src, w, "expected an object {\"cone\": degrees, \"twist\": [min, max]}");
  if (const json* c = optional_field(l, "cone")) lim.cone = number(*c, src, w + ".cone");
  if (const json* tw = optional_field(l, "twist")) {
    const auto a = numbers<2>(*tw, src, w + ".twist");
    lim.twist_min = a[0], lim.twist_max = a[1];
  }
  if (!(lim.cone >= 0 && lim.cone <= 180))
    bad(src, w + ".cone", "the cone must be 0 to 180 degrees (a negative cone excludes the rest pose)");
  if (!(lim.twist_min <= 0 && lim.twist_max >= 0 && lim.twist_min >= -180 && lim.twist_max <= 180))
    bad(src, w + ".twist", "the twist range must hold 0 (the rest pose) and lie within [-180, 180] degrees");
  return lim;
}

TreeRig rig_from_json(const json& r, const std::string& src, const SkeletonTree& t) {
  TreeRig rig;
  if (!r.is_object()) bad(src, "rig", "expected an object");
  if (const json* f = optional_field(r, "format"))
    if (!f->is_string() || f->get<std::string>() != "voxrig-rig") bad(src, "rig.format", "expected \"voxrig-rig\"");
  if (const json* v = optional_field(r, "significance")) rig.significance = number(*v, src, "rig.significance");
  if (const json* v = optional_field(r, "bones")) rig.bones = int(integer(*v, src, "rig.bones"));
  if (const json* v = optional_field(r, "bend")) rig.bend = number(*v, src, "rig.bend");
  if (const json* v = optional_field(r, "blend")) rig.blend = boolean(*v, src, "rig.blend");
  const long long n = (long long)t.nodes.size();
  if (const json* c = optional_field(r, "cuts")) {
    if (!c->is_array()) bad(src, "rig.cuts", "expected an array of node ids");
    for (std::size_t i = 0; i < c->size(); ++i) {
      const long long id = integer((*c)[i], src, "rig.cuts[" + std::to_string(i) + "]");
      if (id < 0 || id >= n) bad(src, "rig.cuts[" + std::to_string(i) + "]", std::to_string(id) + " is not a node id");
      rig.cuts.push_back(int(id));
    }
  }
  const json& js = field(r, "joints", src, "rig");
  if (!js.is_array() || js.empty()) bad(src, "rig.joints", "expected a non-empty array");
  std::vector<char> used(t.nodes.size(), 0);
  for (std::size_t i = 0; i < js.size(); ++i) {
    const std::string w = "rig.joints[" + std::to_string(i) + "]";
    const json& jj = js[i];
    if (!jj.is_object()) bad(src, w, "expected an object");
    RigJoint jt;
    const json& name = field(jj, "name", src, w);
    if (!name.is_string() || name.get<std::string>().empty() || name.get<std::string>().size() > 200)
      bad(src, w + ".name", "expected a joint name (1 to 200 characters)");
    jt.name = name.get<std::string>();
    for (const RigJoint& o : rig.joints)
      if (o.name == jt.name) bad(src, w + ".name", "'" + jt.name + "' names two joints");
    const json& kind = field(jj, "kind", src, w);
    if (!kind.is_string()) bad(src, w + ".kind", "expected root, branch, end or bend");
    jt.kind = kind.get<std::string>();
    if (jt.kind != "root" && jt.kind != "branch" && jt.kind != "end" && jt.kind != "bend")
      bad(src, w + ".kind", "'" + jt.kind + "' is not root, branch, end or bend");
    const long long node = integer(field(jj, "node", src, w), src, w + ".node");
    if (node < 0 || node >= n) bad(src, w + ".node", std::to_string(node) + " is not a node id");
    if (used[std::size_t(node)]) bad(src, w + ".node", "node " + std::to_string(node) + " carries two joints");
    used[std::size_t(node)] = 1;
    jt.node = int(node);
    if (i > 0 && jt.node <= rig.joints.back().node) bad(src, w + ".node", "joints must be listed in node order");
    const json& par = field(jj, "parent", src, w);
    if (par.is_null()) {
      if (t.nodes[std::size_t(node)].parent >= 0) bad(src, w + ".parent", "only a root node's joint has no parent");
    } else {
      if (!par.is_string()) bad(src, w + ".parent", "expected the parent joint's name or null");
      for (std::size_t q = 0; q < rig.joints.size(); ++q)
        if (rig.joints[q].name == par.get<std::string>()) jt.parent = int(q);
      if (jt.parent < 0) bad(src, w + ".parent", "'" + par.get<std::string>() + "' is not a joint listed before it");
      // The parent joint must be the first joint up the tree from this one.
      int u = t.nodes[std::size_t(node)].parent;
      while (u >= 0 && !used[std::size_t(u)]) u = t.nodes[std::size_t(u)].parent;
      if (u != rig.joints[std::size_t(jt.parent)].node)
        bad(src, w + ".parent", "'" + par.get<std::string>() + "' is not the first joint up the tree from node " + std::to_string(node));
    }
    if (const json* s = optional_field(jj, "significance")) jt.significance = number(*s, src, w + ".significance");
    if (const json* l = optional_field(jj, "limits")) jt.limits = limits_from_json(*l, src, w + ".limits");
    rig.joints.push_back(std::move(jt));
  }
  for (long long i = 0; i < n; ++i)
    if (t.nodes[std::size_t(i)].parent < 0 && !used[std::size_t(i)])
      bad(src, "rig.joints", "root node " + std::to_string(i) + " has no joint");
  if (rig.joints.front().parent >= 0 || rig.joints.front().node != t.root)
    bad(src, "rig.joints[0]", "the first joint must sit on the tree's root");
  return rig;
}

// Parent links form a forest; roots, the main root and the total weight.
void finish_tree(const json& j, const std::string& src, SkeletonTree& t) {
  const long long n = (long long)t.nodes.size();
  // Parent links must form a forest: walk up from every node with memoised depth states.
  std::vector<char> state(t.nodes.size(), 0);  // 0 unseen, 1 on the current path, 2 done
  for (long long i = 0; i < n; ++i) {
    std::vector<int> path;
    int u = int(i);
    while (u >= 0 && state[std::size_t(u)] == 0) {
      state[std::size_t(u)] = 1;
      path.push_back(u);
      u = t.nodes[std::size_t(u)].parent;
    }
    if (u >= 0 && state[std::size_t(u)] == 1)
      bad(src, "nodes[" + std::to_string(u) + "].parent", "the parent links form a cycle");
    for (int p2 : path) state[std::size_t(p2)] = 2;
  }
  for (long long i = 0; i < n; ++i)
    if (t.nodes[std::size_t(i)].parent < 0) t.roots.push_back(int(i));
  const long long root = integer(field(j, "root", src, ""), src, "root");
  if (root < 0 || root >= n || t.nodes[std::size_t(root)].parent != -1)
    bad(src, "root", "must be the id of a node whose parent is -1");
  t.root = int(root);
  // roots[0] is the main root.
  std::stable_partition(t.roots.begin(), t.roots.end(), [&](int r) { return r == t.root; });
  if (auto it = j.find("total_weight"); it != j.end()) t.total_weight = number(*it, src, "total_weight");
  if (auto it = j.find("rig"); it != j.end() && !it->is_null()) t.rig = rig_from_json(*it, src, t);
}

}  // namespace

SkeletonTree tree_from_json(const json& j, const std::string& src) {
  SkeletonTree t;
  header_from_json(j, src, t);
  const json& nodes = field(j, "nodes", src, "");
  if (!nodes.is_array()) bad(src, "nodes", "expected an array");
  if (nodes.empty()) bad(src, "nodes", "the tree has no nodes");
  const long long n = (long long)nodes.size();
  t.nodes.resize(nodes.size());
  for (long long i = 0; i < n; ++i) {
    const std::string w = "nodes[" + std::to_string(i) + "]";
    const json& nj = nodes[std::size_t(i)];
    if (!nj.is_object()) bad(src, w, "expected an object");
    if (integer(field(nj, "id", src, w), src, w + ".id") != i)
      bad(src, w + ".id", "ids must be 0, 1, 2, ... in file order");
    TreeNode& nd = t.nodes[std::size_t(i)];
    const auto v = numbers<3>(field(nj, "voxel", src, w), src, w + ".voxel");
    for (int a = 0; a < 3; ++a) {
      if (v[a] != std::floor(v[a]) || v[a] < 0 || v[a] >= t.grid.dims[a])
        bad(src, w + ".voxel", "not a voxel of the grid");
      nd.voxel[a] = int(v[a]);
    }
    const auto p = numbers<3>(field(nj, "position", src, w), src, w + ".position");
    nd.position = Vec3(p[0], p[1], p[2]);
    nd.dt = number(field(nj, "dt", src, w), src, w + ".dt");
    if (nd.dt < 0) bad(src, w + ".dt", "a radius cannot be negative");
    const long long par = integer(field(nj, "parent", src, w), src, w + ".parent");
    if (par < -1 || par >= n || par == i) bad(src, w + ".parent", std::to_string(par) + " is not another node's id");
    nd.parent = int(par);
    if (auto it = nj.find("cmb"); it != nj.end()) nd.cmb = boolean(*it, src, w + ".cmb");
    if (auto it = nj.find("bridge"); it != nj.end()) nd.bridge = boolean(*it, src, w + ".bridge");
    if (auto it = nj.find("rotation"); it != nj.end()) {
      const auto q = numbers<4>(*it, src, w + ".rotation");
      const double len = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
      if (!(std::abs(len - 1) < 1e-6)) bad(src, w + ".rotation", "not a unit quaternion [w, x, y, z]");
      nd.rotation = Eigen::Quaterniond(q[0], q[1], q[2], q[3]);
    }
  }
  finish_tree(j, src, t);
  return t;
}

namespace {

// ---- Fast text I/O for large trees -------------------------------------------------------
// Writing: the header through nlohmann (small), the nodes with std::to_chars (shortest
// round-trip numbers) into one buffer. Reading: the nodes array by a strict hand-written parser
// (std::from_chars); anything it does not expect falls back to the general reader, which names
// the problem. Both exceed 100 MB/s (bench/bench_tree_io.cpp).

void put(std::string& out, double v) {
  char buf[32];
  if (v == std::floor(v) && std::abs(v) < 1e15) {
    const auto r = std::to_chars(buf, buf + sizeof buf, static_cast<long long>(v));
    out.append(buf, r.ptr);
    return;
  }
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}
void put(std::string& out, long long v) {
  char buf[24];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}
template <class V>
void put3(std::string& out, const char* key, const V& a, const V& b, const V& c) {
  out += key;
  out += '[';
  put(out, a);
  out += ", ";
  put(out, b);
  out += ", ";
  put(out, c);
  out += ']';
}

void node_lines(const SkeletonTree& t, std::size_t begin, std::size_t end, std::string& out) {
  out.reserve((end - begin) * 160);
  for (std::size_t i = begin; i < end; ++i) {
    const TreeNode& n = t.nodes[i];
    const Vec3 w = t.grid.index_to_world(n.position);
    out += "  {\"id\": ";
    put(out, static_cast<long long>(i));
    put3(out, ", \"voxel\": ", (long long)n.voxel[0], (long long)n.voxel[1], (long long)n.voxel[2]);
    put3(out, ", \"position\": ", n.position.x(), n.position.y(), n.position.z());
    put3(out, ", \"world\": ", w.x(), w.y(), w.z());
    out += ", \"parent\": ";
    put(out, static_cast<long long>(n.parent));
    out += ", \"dt\": ";
    put(out, n.dt);
    if (n.cmb) out += ", \"cmb\": true";
    if (n.bridge) out += ", \"bridge\": true";
    if (n.rotation.w() != 1 || n.rotation.x() != 0 || n.rotation.y() != 0 || n.rotation.z() != 0) {
      out += ", \"rotation\": [";
      put(out, n.rotation.w());
      for (double c : {n.rotation.x(), n.rotation.y(), n.rotation.z()}) {
        out += ", ";
        put(out, c);
      }
      out += ']';
    }
    out += i + 1 < t.nodes.size() ? "},\n" : "}\n";
  }
}

// Writes the nodes array to f: chunks formatted on all cores, a batch at a time, into buffers
// that are reused (fresh memory costs page faults that dominate otherwise).
void write_nodes(std::FILE* f, const SkeletonTree& t) {
  const std::size_t n = t.nodes.size(), chunk = 4096, batch = 32;
  std::vector<std::string> parts(batch);
  std::fputs("[\n", f);
  for (std::size_t b0 = 0; b0 < n; b0 += chunk * batch) {
    const std::size_t chunks = std::min(batch, (n - b0 + chunk - 1) / chunk);
    tbb::parallel_for(std::size_t(0), chunks, [&](std::size_t c) {
      parts[c].clear();
      const std::size_t lo = b0 + c * chunk;
      node_lines(t, lo, std::min(n, lo + chunk), parts[c]);
    });
    for (std::size_t c = 0; c < chunks; ++c) std::fwrite(parts[c].data(), 1, parts[c].size(), f);
  }
  std::fputs(" ]", f);
}

struct Cursor {
  const char* p;
  const char* end;
  void ws() {
    while (p < end && (*p == ' ' || *p == '\n' || *p == '\r' || *p == '\t')) ++p;
  }
  bool eat(char c) {
    ws();
    if (p < end && *p == c) {
      ++p;
      return true;
    }
    return false;
  }
  bool number(double& v) {
    ws();
    const auto r = std::from_chars(p, end, v);
    if (r.ec != std::errc() || !std::isfinite(v)) return false;
    p = r.ptr;
    return true;
  }
  bool integer(long long& v) {
    ws();
    const auto r = std::from_chars(p, end, v);
    if (r.ec != std::errc()) return false;
    if (r.ptr < end && (*r.ptr == '.' || *r.ptr == 'e' || *r.ptr == 'E')) return false;  // not an integer
    p = r.ptr;
    return true;
  }
  template <std::size_t N>
  bool integers(std::array<long long, N>& a) {
    if (!eat('[')) return false;
    for (std::size_t i = 0; i < N; ++i)
      if ((i && !eat(',')) || !integer(a[i])) return false;
    return eat(']');
  }
  // An array of numbers whose values are not needed ("world").
  bool skip_numbers() {
    if (!eat('[')) return false;
    while (p < end && *p != ']') {
      const char ch = *p;
      if (!((ch >= '0' && ch <= '9') || ch == '-' || ch == '+' || ch == '.' || ch == 'e' || ch == 'E' || ch == ',' ||
            ch == ' ' || ch == '\n' || ch == '\r' || ch == '\t'))
        return false;
      ++p;
    }
    return eat(']');
  }
  bool key(std::string_view& k) {
    if (!eat('"')) return false;
    const char* s = p;
    while (p < end && *p != '"' && *p != '\\') ++p;
    if (p >= end || *p != '"') return false;
    k = std::string_view(s, std::size_t(p - s));
    ++p;
    return eat(':');
  }
  template <std::size_t N>
  bool numbers(std::array<double, N>& a) {
    if (!eat('[')) return false;
    for (std::size_t i = 0; i < N; ++i)
      if ((i && !eat(',')) || !number(a[i])) return false;
    return eat(']');
  }
  // Skips any JSON value (for finding the nodes array at the top level).
  // Skips one value. Nesting past json_util::kMaxJsonDepth gives up (false), so that the general
  // reader says why: the recursion is bounded (100,000 nested brackets overflowed the stack).
  bool skip(int depth = 0) {
    ws();
    if (p >= end || depth > kMaxJsonDepth) return false;
    if (*p == '"') {
      for (++p; p < end && *p != '"'; ++p)
        if (*p == '\\') ++p;
      if (p >= end) return false;
      ++p;
      return true;
    }
    if (*p == '{' || *p == '[') {
      const char close = *p == '{' ? '}' : ']';
      ++p;
      if (eat(close)) return true;
      do {
        if (close == '}') {
          std::string_view k;
          if (!key(k)) return false;
        }
        if (!skip(depth + 1)) return false;
      } while (eat(','));
      return eat(close);
    }
    while (p < end && *p != ',' && *p != '}' && *p != ']' && *p != ' ' && *p != '\n' && *p != '\r' && *p != '\t') ++p;
    return true;
  }
};

// Parses the nodes array at c; false on anything the general reader should judge.
bool fast_nodes(Cursor& c, SkeletonTree& t) {
  if (!c.eat('[')) return false;
  std::vector<TreeNode>& nodes = t.nodes;
  nodes.clear();
  nodes.reserve(std::size_t(c.end - c.p) / 120 + 16);
  if (c.eat(']')) return false;  // empty: the general reader says so
  do {
    if (!c.eat('{')) return false;
    TreeNode nd;
    bool has_id = false, has_voxel = false, has_pos = false, has_dt = false, has_parent = false;
    double parent = 0;
    do {
      std::string_view k;
      if (!c.key(k)) return false;
      if (k == "id") {
        long long v;
        if (!c.integer(v) || v != (long long)nodes.size()) return false;
        has_id = true;
      } else if (k == "voxel") {
        std::array<long long, 3> v;
        if (!c.integers(v)) return false;
        for (int a = 0; a < 3; ++a) {
          if (v[std::size_t(a)] < 0 || v[std::size_t(a)] >= t.grid.dims[std::size_t(a)]) return false;
          nd.voxel[std::size_t(a)] = int(v[std::size_t(a)]);
        }
        has_voxel = true;
      } else if (k == "position") {
        std::array<double, 3> v;
        if (!c.numbers(v)) return false;
        nd.position = Vec3(v[0], v[1], v[2]);
        has_pos = true;
      } else if (k == "world") {
        if (!c.skip_numbers()) return false;
      } else if (k == "dt") {
        if (!c.number(nd.dt) || nd.dt < 0) return false;
        has_dt = true;
      } else if (k == "parent") {
        long long par;
        if (!c.integer(par) || par < -1 || par > 2000000000LL) return false;
        parent = double(par);
        has_parent = true;
      } else if (k == "cmb" || k == "bridge") {
        c.ws();
        bool& flag = k == "cmb" ? nd.cmb : nd.bridge;
        if (c.end - c.p >= 4 && std::string_view(c.p, 4) == "true") flag = true, c.p += 4;
        else if (c.end - c.p >= 5 && std::string_view(c.p, 5) == "false") c.p += 5;
        else return false;
      } else if (k == "rotation") {
        std::array<double, 4> q;
        if (!c.numbers(q)) return false;
        const double len = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
        if (!(std::abs(len - 1) < 1e-6)) return false;
        nd.rotation = Eigen::Quaterniond(q[0], q[1], q[2], q[3]);
      } else {
        if (!c.skip()) return false;  // unknown keys are ignored, as by the general reader
      }
    } while (c.eat(','));
    if (!c.eat('}') || !has_id || !has_voxel || !has_pos || !has_dt || !has_parent) return false;
    nd.parent = int(parent);
    nodes.push_back(nd);
  } while (c.eat(','));
  if (!c.eat(']')) return false;
  const long long n = (long long)nodes.size();
  for (long long i = 0; i < n; ++i) {
    const int par = nodes[std::size_t(i)].parent;
    if (par >= n || par == i) return false;
  }
  return true;
}

// The file's bytes, mapped read-only (no copy; pages come from the page cache).
class MappedFile {
 public:
  explicit MappedFile(const std::string& path) {
    fd_ = ::open(path.c_str(), O_RDONLY);
    if (fd_ < 0) throw IoError("cannot open '" + path + "'");
    struct stat st {};
    if (::fstat(fd_, &st) != 0) {
      ::close(fd_);
      throw IoError("cannot read '" + path + "'");
    }
    size_ = std::size_t(st.st_size);
    if (size_ > 0) {
      void* p = ::mmap(nullptr, size_, PROT_READ, MAP_PRIVATE | MAP_POPULATE, fd_, 0);
      if (p == MAP_FAILED) {
        ::close(fd_);
        throw IoError("cannot read '" + path + "'");
      }
      data_ = static_cast<const char*>(p);
    }
  }
  ~MappedFile() {
    if (data_) ::munmap(const_cast<char*>(data_), size_);
    if (fd_ >= 0) ::close(fd_);
  }
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;
  std::string_view text() const { return {data_ ? data_ : "", size_}; }

 private:
  int fd_ = -1;
  const char* data_ = nullptr;
  std::size_t size_ = 0;
};

}  // namespace

namespace {

// The file at `file`; errors name `path`.
void write_tree_to(const std::filesystem::path& file, const std::filesystem::path& path, const SkeletonTree& tree) {
  json h = header_to_json(tree);
  h["nodes"] = json::array();
  const std::string text = h.dump(1);
  const std::string marker = "\"nodes\": []";
  const auto at = text.rfind(marker) + marker.size() - 2;
  std::FILE* f = std::fopen(file.c_str(), "wb");
  if (!f) throw IoError("cannot open '" + path.string() + "' for writing");
  std::vector<char> buf(1 << 20);
  std::setvbuf(f, buf.data(), _IOFBF, buf.size());
  std::fwrite(text.data(), 1, at, f);
  write_nodes(f, tree);
  std::fwrite(text.data() + at + 2, 1, text.size() - at - 2, f);
  std::fputc('\n', f);
  const bool failed = std::ferror(f) != 0;
  if (std::fclose(f) != 0 || failed) throw IoError("cannot write '" + path.string() + "'");
}

}  // namespace

void write_tree(const std::filesystem::path& path, const SkeletonTree& tree) {
  AtomicOutput out(path);
  write_tree_to(out.path(), path, tree);
  out.commit();
}

void write_tree_in_place(const std::filesystem::path& path, const SkeletonTree& tree) { write_tree_to(path, path, tree); }

SkeletonTree read_tree(const std::filesystem::path& path) {
  const std::string src = path.string();
  if (std::filesystem::is_directory(path)) throw IoError("'" + src + "' is a folder, not a tree file");
  protect_input(path);
  const MappedFile file(src);
  const std::string_view text = file.text();
  // Fast path: find the top-level "nodes" value, parse it by hand, the rest with nlohmann.
  Cursor c{text.data(), text.data() + text.size()};
  const char* nodes_begin = nullptr;
  if (c.eat('{')) {
    do {
      std::string_view k;
      if (!c.key(k)) break;
      c.ws();
      if (k == "nodes") {
        nodes_begin = c.p;
        break;
      }
      if (!c.skip()) break;
    } while (c.eat(','));
  }
  if (nodes_begin) {
    SkeletonTree t;
    Cursor nc{nodes_begin, text.data() + text.size()};
    // The header is needed first (grid dims bound the voxels): parse it with the nodes cut out.
    Cursor skipper{nodes_begin, text.data() + text.size()};
    if (skipper.skip()) {
      std::string header;
      header.reserve(std::size_t(nodes_begin - text.data()) + std::size_t(text.data() + text.size() - skipper.p) + 2);
      header.append(text.data(), nodes_begin);
      header += "[]";
      header.append(skipper.p, text.data() + text.size());
      json h;
      bool parsed = true;
      try {
        h = parse_depth_limited(header);
      } catch (const json::exception&) {
        parsed = false;
      } catch (const TooDeep&) {
        parsed = false;  // the general reader says so
      }
      if (parsed && h.is_object()) {
        try {
          header_from_json(h, src, t);
        } catch (const InvalidData&) {
          parsed = false;  // the general reader reports it
        }
        if (parsed && fast_nodes(nc, t)) {
          finish_tree(h, src, t);
          return t;
        }
      }
    }
  }
  return tree_from_json(parse_text(std::string(text), src), src);
}

namespace json_util {
json parse_file(const std::string& path) {
  protect_input(path);
  std::ifstream f(path, std::ios::binary);
  if (!f) {
    std::error_code ec;
    throw IoError("cannot open '" + path + "'" + (std::filesystem::exists(path, ec) ? "" : ": no such file"));
  }
  std::stringstream ss;
  ss << f.rdbuf();
  if (f.bad()) throw IoError("cannot read '" + path + "'");
  return parse_text(ss.str(), path);
}

json parse_text(const std::string& text, const std::string& path) {
  try {
    return parse_depth_limited(text);
  } catch (const TooDeep& e) {
    throw InvalidData(path + ": malformed JSON: " + e.what());
  } catch (const json::parse_error& e) {
    throw InvalidData(path + ": malformed JSON at byte " + std::to_string(e.byte));
  } catch (const json::exception& e) {  // e.g. a number too large for a double
    throw InvalidData(path + ": malformed JSON: " + std::string(e.what()).substr(std::string(e.what()).find(']') + 2));
  }
}
}  // namespace json_util

Provenance provenance_from_json(const nlohmann::json& j, const std::string& source) {
  if (!j.is_object()) bad(source, "top level", "expected a JSON object");
  Provenance p;
  provenance_fields(j, source, p);
  return p;
}

}  // namespace voxrig
