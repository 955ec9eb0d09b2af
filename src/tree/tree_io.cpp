#include "voxrig/tree/tree_io.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "voxrig/core/atomic_file.hpp"
#include "voxrig/core/error.hpp"
#include "../core/json_util.hpp"

namespace voxrig {

using nlohmann::json;

json tree_to_json(const SkeletonTree& t) {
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
    if (n.rotation.w() != 1 || n.rotation.x() != 0 || n.rotation.y() != 0 || n.rotation.z() != 0)
      nj["rotation"] = {n.rotation.w(), n.rotation.x(), n.rotation.y(), n.rotation.z()};
    nodes.push_back(std::move(nj));
  }
  j["nodes"] = std::move(nodes);
  return j;
}

using namespace json_util;

SkeletonTree tree_from_json(const json& j, const std::string& src) {
  SkeletonTree t;
  if (!j.is_object()) bad(src, "top level", "expected a JSON object");
  const json& fmt = field(j, "format", src, "");
  if (!fmt.is_string() || fmt.get<std::string>() != "voxrig-skeleton-tree")
    bad(src, "format", "not a voxrig skeleton tree (expected \"voxrig-skeleton-tree\")");
  if (integer(field(j, "version", src, ""), src, "version") != 1)
    bad(src, "version", "unsupported version (this voxrig reads version 1)");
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
  t.alpha = number(field(j, "alpha", src, ""), src, "alpha");
  if (t.alpha < 0 || t.alpha > 1) bad(src, "alpha", "outside [0, 1]");
  if (auto it = j.find("lossless"); it != j.end() && it->is_boolean()) t.lossless = it->get<bool>();
  if (auto it = j.find("cull_distance"); it != j.end() && !it->is_null())
    t.cull_distance = number(*it, src, "cull_distance");
  if (auto it = j.find("object_voxels"); it != j.end() && it->is_number_unsigned())
    t.object_voxels = it->get<std::size_t>();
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
    if (auto it = nj.find("cmb"); it != nj.end() && it->is_boolean()) nd.cmb = it->get<bool>();
    if (auto it = nj.find("rotation"); it != nj.end()) {
      const auto q = numbers<4>(*it, src, w + ".rotation");
      const double len = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
      if (!(std::abs(len - 1) < 1e-6)) bad(src, w + ".rotation", "not a unit quaternion [w, x, y, z]");
      nd.rotation = Eigen::Quaterniond(q[0], q[1], q[2], q[3]);
    }
  }
  // Parent links must form a forest: walk up from every node with memoised depth states.
  std::vector<char> state(nodes.size(), 0);  // 0 unseen, 1 on the current path, 2 done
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
  if (auto it = j.find("total_weight"); it != j.end() && it->is_number())
    t.total_weight = it->get<double>();
  return t;
}

void write_tree(const std::filesystem::path& path, const SkeletonTree& tree) {
  write_text_file(path, tree_to_json(tree).dump(1) + "\n");
}

SkeletonTree read_tree(const std::filesystem::path& path) {
  return tree_from_json(parse_file(path.string()), path.string());
}

namespace json_util {
json parse_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw IoError("cannot open '" + path + "'");
  std::stringstream ss;
  ss << f.rdbuf();
  if (f.bad()) throw IoError("cannot read '" + path + "'");
  try {
    return json::parse(ss.str());
  } catch (const json::parse_error& e) {
    throw InvalidData(path + ": malformed JSON at byte " + std::to_string(e.byte));
  } catch (const json::exception& e) {  // e.g. a number too large for a double
    throw InvalidData(path + ": malformed JSON: " + std::string(e.what()).substr(std::string(e.what()).find(']') + 2));
  }
}
}  // namespace json_util

}  // namespace voxrig
