#include "voxrig/model/model.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <map>
#include <numeric>

#include "../core/json_util.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/core/memory.hpp"
#include "voxrig/core/segment.hpp"

namespace voxrig {

using namespace json_util;

void ModelSkeleton::validate() const {
  grid.validate();
  if (nodes.empty()) throw InvalidData("the model has no nodes");
  std::map<std::string, int> ids;
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    const auto& n = nodes[i];
    if (!ids.emplace(n.id, int(i)).second) throw InvalidData("the model names node '" + n.id + "' twice");
    if (!std::isfinite(n.radius) || n.radius < 0)
      throw InvalidData("node '" + n.id + "': the radius must be a finite number >= 0");
    if (!n.position.allFinite()) throw InvalidData("node '" + n.id + "': the position must be finite");
  }
  // A forest: union-find finds the edge that closes a cycle.
  std::vector<int> parent(nodes.size());
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int x) {
    while (parent[std::size_t(x)] != x) x = parent[std::size_t(x)] = parent[std::size_t(parent[std::size_t(x)])];
    return x;
  };
  for (const auto& e : edges) {
    for (int v : e)
      if (v < 0 || std::size_t(v) >= nodes.size()) throw InvalidData("an edge names a node the model does not have");
    const std::string name = "edge " + nodes[std::size_t(e[0])].id + " - " + nodes[std::size_t(e[1])].id;
    if (e[0] == e[1]) throw InvalidData(name + " joins a node to itself");
    const int a = find(e[0]), b = find(e[1]);
    if (a == b) throw InvalidData(name + " closes a cycle: a model's edges form a tree (or a forest)");
    parent[std::size_t(a)] = b;
  }
}

namespace {

ModelSkeleton model_from_json(const json& j, const std::string& src) {
  ModelSkeleton m;
  if (const json* f = optional_field(j, "format"); f && (!f->is_string() || f->get<std::string>() != "voxrig-model"))
    bad(src, "format", "expected \"voxrig-model\"");
  if (const json* v = optional_field(j, "version"); v && integer(*v, src, "version") != 1)
    bad(src, "version", "this voxrig reads version 1");
  const json& g = field(j, "grid", src, "");
  const auto d = numbers<3>(field(g, "dims", src, "grid"), src, "grid.dims");
  for (int a = 0; a < 3; ++a) {
    if (d[std::size_t(a)] != std::floor(d[std::size_t(a)]) || d[std::size_t(a)] < 1 || d[std::size_t(a)] > 65536)
      bad(src, "grid.dims", "expected three integers in 1..65536");
    m.grid.dims[std::size_t(a)] = int(d[std::size_t(a)]);
  }
  if (const json* s = optional_field(g, "spacing")) m.grid.spacing = numbers<3>(*s, src, "grid.spacing");
  if (const json* o = optional_field(g, "origin")) m.grid.origin = numbers<3>(*o, src, "grid.origin");
  for (double s : m.grid.spacing)
    if (s <= 0) bad(src, "grid.spacing", "expected three numbers > 0");
  if (const json* u = optional_field(j, "units")) {
    if (!u->is_string() || (u->get<std::string>() != "voxels" && u->get<std::string>() != "mm"))
      bad(src, "units", "expected \"voxels\" or \"mm\"");
    m.in_mm = u->get<std::string>() == "mm";
  }
  const json& nodes = field(j, "nodes", src, "");
  if (!nodes.is_array() || nodes.empty()) bad(src, "nodes", "expected a non-empty array");
  std::map<std::string, int> index;
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    const std::string where = "nodes[" + std::to_string(i) + "]";
    const json& n = nodes[i];
    ModelNode node;
    if (const json* id = optional_field(n, "id")) {
      if (id->is_string()) node.id = id->get<std::string>();
      else if (id->is_number_integer()) node.id = std::to_string(integer(*id, src, where + ".id"));
      else bad(src, where + ".id", "expected a string or an integer");
    } else {
      node.id = std::to_string(i);
    }
    const auto p = numbers<3>(field(n, "position", src, where), src, where + ".position");
    node.position = Vec3(p[0], p[1], p[2]);
    node.radius = number(field(n, "radius", src, where), src, where + ".radius");
    if (node.radius < 0) bad(src, where + ".radius", "a radius must be >= 0");
    if (!index.emplace(node.id, int(i)).second) bad(src, where + ".id", "node '" + node.id + "' is named twice");
    m.nodes.push_back(node);
  }
  if (const json* edges = optional_field(j, "edges")) {
    if (!edges->is_array()) bad(src, "edges", "expected an array of [node, node] pairs");
    for (std::size_t i = 0; i < edges->size(); ++i) {
      const std::string where = "edges[" + std::to_string(i) + "]";
      const json& e = (*edges)[i];
      if (!e.is_array() || e.size() != 2) bad(src, where, "expected a pair [node, node]");
      std::array<int, 2> ab{};
      for (std::size_t k = 0; k < 2; ++k) {
        const json& v = e[k];
        std::string id;
        if (v.is_string()) id = v.get<std::string>();
        else if (v.is_number_integer()) id = std::to_string(integer(v, src, where));
        else bad(src, where, "expected node ids (strings, or integers for unnamed nodes)");
        const auto it = index.find(id);
        if (it == index.end()) bad(src, where, "unknown node '" + id + "'");
        ab[k] = it->second;
      }
      m.edges.push_back(ab);
    }
  }
  try {
    m.validate();
  } catch (const InvalidData& e) {
    throw InvalidData(src + ": " + e.what());
  }
  return m;
}

}  // namespace

ModelSkeleton parse_model(const std::string& text, const std::string& source) {
  return model_from_json(parse_text(text, source), source);
}

ModelSkeleton read_model(const std::filesystem::path& path) {
  return model_from_json(parse_file(path.string()), path.string());
}

namespace {

// One round cone (or a sphere when a == b) in index space, with per-axis scale S.
struct Cone {
  Vec3 a, b;  // scaled (S applied): lengths in the model's unit
  double ra, rb;
  Index3 lo, hi;  // voxel box (clipped to the grid)
};

// max over t of r(t) - |q - c(t)| > 0, exactly as the header states.
bool inside(const Cone& c, const Vec3& q) {
  const Vec3 d = c.b - c.a, w = q - c.a;
  const double L2 = d.squaredNorm(), k = c.rb - c.ra;
  if (L2 == 0) {
    const double r = std::max(c.ra, c.rb);
    return w.squaredNorm() < r * r;
  }
  const double L = std::sqrt(L2), s = w.dot(d) / L2;
  double t;
  if (std::abs(k) >= L) {
    t = k > 0 ? 1 : 0;
  } else if (k == 0) {
    t = std::clamp(s, 0.0, 1.0);
  } else {
    const double h2 = std::max(0.0, w.squaredNorm() - s * s * L2);
    t = std::clamp(s + k * std::sqrt(h2) / (L * std::sqrt(L2 - k * k)), 0.0, 1.0);
  }
  const Vec3 off = w - t * d;
  const double r = c.ra + t * k;
  if (k == 0) return off.squaredNorm() < r * r;
  return r - off.norm() > 0;
}

}  // namespace

Mask model_volume(const ModelSkeleton& model, Progress& progress) {
  model.validate();
  const Geometry& g = model.grid;
  check_memory(grid_bytes(g.dims[0], g.dims[1], g.dims[2], 1), "the model's grid");
  // Scale: lengths in mm (S = spacing) or in voxels (S = 1); positions to index space first.
  const Vec3 S = model.in_mm ? Vec3(g.spacing[0], g.spacing[1], g.spacing[2]) : Vec3(1, 1, 1);
  auto index_of = [&](const ModelNode& n) { return model.in_mm ? g.world_to_index(n.position) : n.position; };
  std::vector<bool> on_edge(model.nodes.size(), false);
  std::vector<Cone> cones;
  auto add = [&](const ModelNode& na, const ModelNode& nb) {
    const Vec3 ia = index_of(na), ib = index_of(nb);
    Cone c{ia.cwiseProduct(S), ib.cwiseProduct(S), na.radius, nb.radius, {}, {}};
    const double r = std::max(na.radius, nb.radius);
    for (int a = 0; a < 3; ++a) {
      const double lo = std::min(ia[a], ib[a]) - r / S[a], hi = std::max(ia[a], ib[a]) + r / S[a];
      c.lo[std::size_t(a)] = int(std::clamp(std::floor(lo), 0.0, double(g.dims[std::size_t(a)])));
      c.hi[std::size_t(a)] = int(std::clamp(std::ceil(hi), -1.0, double(g.dims[std::size_t(a)] - 1)));
    }
    cones.push_back(c);
  };
  for (const auto& e : model.edges) {
    add(model.nodes[std::size_t(e[0])], model.nodes[std::size_t(e[1])]);
    on_edge[std::size_t(e[0])] = on_edge[std::size_t(e[1])] = true;
  }
  for (std::size_t i = 0; i < model.nodes.size(); ++i)
    if (!on_edge[i]) add(model.nodes[i], model.nodes[i]);
  Mask out(g);
  std::atomic<int> done{0};
  tbb::parallel_for(0, g.dims[2], [&](int k) {
    if (progress.cancelled()) return;
    for (const Cone& c : cones) {
      if (k < c.lo[2] || k > c.hi[2]) continue;
      for (int j = c.lo[1]; j <= c.hi[1]; ++j) {
        std::uint8_t* row = &out(0, j, k);
        for (int i = c.lo[0]; i <= c.hi[0]; ++i)
          if (!row[i] && inside(c, Vec3(i, j, k).cwiseProduct(S))) row[i] = 1;
      }
    }
    progress.update("model", double(++done) / g.dims[2]);
  });
  progress.check();
  if (count_nonzero(out) == 0)
    throw InvalidData("the model holds no voxel of its grid (nodes outside it, or radii too small)");
  return out;
}

}  // namespace voxrig
