// SWC, VTK PolyData XML, 3D Slicer markups and the branch table.
#include "voxrig/path/centerline_formats.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <unordered_map>
#include <cstdio>
#include <cstring>
#include <string_view>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "voxrig/core/atomic_file.hpp"
#include "voxrig/core/error.hpp"

namespace voxrig {

namespace {

// A number as printf's "%.9g" writes it (std::to_chars promises the same text, without the locale
// and format parsing that made printf most of a connectomics folder's writing time).
void append_num(std::string& out, double v) {
  char b[32];
  const auto r = std::to_chars(b, b + sizeof b, v, std::chars_format::general, 9);
  out.append(b, r.ptr);
}

std::string num(double v) {
  std::string s;
  append_num(s, v);
  return s;
}

// A VTK XML PolyData file being written: the XML, and the arrays' bytes for its raw appended
// section (each block a UInt64 byte count, then the values, little-endian as the header says).
// Binary keeps a connectomics folder's millions of samples fast to write and read, and exact.
struct Vtp {
  std::ostringstream xml;
  std::string blob;
  template <class T>
  Vtp& operator<<(const T& v) {
    xml << v;
    return *this;
  }
  // Writes the file (staged, then moved into place) without joining its parts in memory.
  void write(const std::filesystem::path& path) {
    xml << "    </Piece>\n  </PolyData>\n  <AppendedData encoding=\"raw\">\n   _";
    const std::string head = xml.str();
    const std::string tail = "\n  </AppendedData>\n</VTKFile>\n";
    AtomicOutput out(path);
    std::FILE* f = std::fopen(out.path().c_str(), "wb");
    if (!f) throw IoError("cannot open '" + path.string() + "' for writing");
    bool ok = std::fwrite(head.data(), 1, head.size(), f) == head.size();
    ok = ok && std::fwrite(blob.data(), 1, blob.size(), f) == blob.size();
    ok = ok && std::fwrite(tail.data(), 1, tail.size(), f) == tail.size();
    if (std::fclose(f) != 0 || !ok) throw IoError("cannot write '" + path.string() + "'");
    std::string().swap(blob);
    out.commit();
  }
};

template <class T>
void append_block(std::string& blob, const std::vector<double>& v) {
  const std::uint64_t bytes = v.size() * sizeof(T);
  blob.append(reinterpret_cast<const char*>(&bytes), sizeof bytes);
  const std::size_t at = blob.size();
  blob.resize(at + bytes);
  for (std::size_t i = 0; i < v.size(); ++i) {
    const T x = static_cast<T>(v[i]);
    std::memcpy(blob.data() + at + i * sizeof(T), &x, sizeof(T));
  }
}

// One VTK XML DataArray of `comps` components (Float64 or Int64), its values appended raw.
void data_array(Vtp& o, const char* type, const char* name, int comps, const std::vector<double>& v) {
  o << "        <DataArray type=\"" << type << "\" Name=\"" << name << "\"";
  if (comps > 1) o << " NumberOfComponents=\"" << comps << "\"";
  o << " format=\"appended\" offset=\"" << o.blob.size() << "\"/>\n";
  if (std::string_view(type) == "Int64")
    append_block<std::int64_t>(o.blob, v);
  else
    append_block<double>(o.blob, v);
}

void points_block(Vtp& o, const std::vector<double>& xyz) {
  o << "      <Points>\n";
  data_array(o, "Float64", "Points", 3, xyz);
  o << "      </Points>\n";
}

// Lines: connectivity and offsets.
void lines_block(Vtp& o, const std::vector<double>& conn, const std::vector<double>& offsets) {
  o << "      <Lines>\n";
  data_array(o, "Int64", "connectivity", 1, conn);
  data_array(o, "Int64", "offsets", 1, offsets);
  o << "      </Lines>\n";
}

std::string vtp_head(std::size_t points, std::size_t lines) {
  return "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" "
         "header_type=\"UInt64\">\n  <PolyData>\n    <Piece NumberOfPoints=\"" +
         std::to_string(points) + "\" NumberOfVerts=\"0\" NumberOfLines=\"" + std::to_string(lines) +
         "\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n";
}

}  // namespace

namespace {

std::string swc_text(const SkeletonTree& t) {
  if (t.nodes.empty()) throw InvalidData("the tree has no nodes: nothing to write as SWC");
  const double mm = t.metric.unit_mm(t.grid);
  std::ostringstream o;
  o << "# SWC written by voxrig: id type x y z radius parent (world mm; type 0 = undefined)\n";
  o << "# grid " << t.grid.dims[0] << "x" << t.grid.dims[1] << "x" << t.grid.dims[2] << ", spacing " << num(t.grid.spacing[0])
    << " " << num(t.grid.spacing[1]) << " " << num(t.grid.spacing[2]) << " mm, metric " << t.metric.name() << ", "
    << t.components() << (t.components() == 1 ? " tree\n" : " trees\n");
  std::string text = o.str();
  text.reserve(text.size() + 48 * t.nodes.size());
  for (std::size_t i = 0; i < t.nodes.size(); ++i) {
    const TreeNode& n = t.nodes[i];
    const Vec3 w = t.grid.index_to_world(n.position);
    text += std::to_string(i + 1);
    text += " 0 ";
    for (const double v : {w.x(), w.y(), w.z(), n.dt * mm}) {
      append_num(text, v);
      text += ' ';
    }
    text += std::to_string(n.parent < 0 ? -1 : n.parent + 1);
    text += '\n';
  }
  return text;
}

}  // namespace

void write_swc(const std::filesystem::path& path, const SkeletonTree& t) { write_text_file(path, swc_text(t)); }

void write_swc_in_place(const std::filesystem::path& path, const SkeletonTree& t) { write_text_in_place(path, swc_text(t)); }

SkeletonTree read_swc(const std::filesystem::path& path, const Provenance& header) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw IoError("cannot read '" + path.string() + "'");
  SkeletonTree t;
  static_cast<Provenance&>(t) = header;
  const double mm = t.metric.unit_mm(t.grid);
  std::unordered_map<long long, int> index;
  std::vector<long long> parent_id;
  std::string line;
  long line_no = 0;
  while (std::getline(f, line)) {
    ++line_no;
    const std::size_t at = line.find_first_not_of(" \t\r");
    if (at == std::string::npos || line[at] == '#') continue;
    std::istringstream in(line);
    long long id = 0, type = 0, parent = 0;
    double x = 0, y = 0, z = 0, r = 0;
    if (!(in >> id >> type >> x >> y >> z >> r >> parent) || !std::isfinite(x) || !std::isfinite(y) ||
        !std::isfinite(z) || !(r >= 0) || !std::isfinite(r))
      throw InvalidData("'" + path.string() + "' line " + std::to_string(line_no) +
                        ": expected 'id type x y z radius parent' with a radius >= 0");
    if (!index.emplace(id, int(t.nodes.size())).second)
      throw InvalidData("'" + path.string() + "' line " + std::to_string(line_no) + ": id " + std::to_string(id) + " repeats");
    TreeNode n;
    n.position = t.grid.world_to_index(Vec3(x, y, z));
    for (int a = 0; a < 3; ++a) n.voxel[std::size_t(a)] = int(std::lround(n.position[a]));
    n.dt = r / mm;
    t.nodes.push_back(n);
    parent_id.push_back(parent);
  }
  if (t.nodes.empty()) throw InvalidData("'" + path.string() + "' holds no SWC node");
  for (std::size_t i = 0; i < t.nodes.size(); ++i) {
    if (parent_id[i] == -1) {
      t.roots.push_back(int(i));
      continue;
    }
    const auto it = index.find(parent_id[i]);
    if (it == index.end())
      throw InvalidData("'" + path.string() + "': node " + std::to_string(i + 1) + "'s parent " +
                        std::to_string(parent_id[i]) + " is no id of the file");
    t.nodes[i].parent = it->second;
  }
  // Every node reaches a root: no cycle.
  std::vector<char> state(t.nodes.size(), 0);  // 0 unseen, 1 on the walk, 2 reaches a root
  std::vector<int> walk;
  for (std::size_t i = 0; i < t.nodes.size(); ++i) {
    int u = int(i);
    walk.clear();
    while (u >= 0 && state[std::size_t(u)] == 0) state[std::size_t(u)] = 1, walk.push_back(u), u = t.nodes[std::size_t(u)].parent;
    if (u >= 0 && state[std::size_t(u)] == 1) throw InvalidData("'" + path.string() + "': the parent links form a cycle");
    for (int v : walk) state[std::size_t(v)] = 2;
  }
  t.root = t.roots.empty() ? 0 : t.roots[0];
  return t;
}

void write_tree_vtp(const std::filesystem::path& path, const SkeletonTree& t) {
  const double mm = t.metric.unit_mm(t.grid);
  std::vector<double> xyz, radius, dt, id, parent, comp, conn, offsets;
  std::vector<int> component(t.nodes.size(), 0);
  for (std::size_t c = 0; c < t.roots.size(); ++c) component[std::size_t(t.roots[c])] = int(c);
  for (std::size_t i = 0; i < t.nodes.size(); ++i) {  // parents come first: inherit the component
    const TreeNode& n = t.nodes[i];
    if (n.parent >= 0) component[i] = component[std::size_t(n.parent)];
    const Vec3 w = t.grid.index_to_world(n.position);
    xyz.insert(xyz.end(), {w.x(), w.y(), w.z()});
    radius.push_back(n.dt * mm), dt.push_back(n.dt), id.push_back(double(i)), parent.push_back(n.parent);
    comp.push_back(component[i]);
    if (n.parent >= 0) {
      conn.insert(conn.end(), {double(n.parent), double(i)});
      offsets.push_back(double(conn.size()));
    }
  }
  Vtp o;
  o << vtp_head(t.nodes.size(), offsets.size());
  o << "      <PointData Scalars=\"Radius\">\n";
  data_array(o, "Float64", "Radius", 1, radius);
  data_array(o, "Float64", "DT", 1, dt);
  data_array(o, "Int64", "NodeId", 1, id);
  data_array(o, "Int64", "ParentId", 1, parent);
  data_array(o, "Int64", "Component", 1, comp);
  o << "      </PointData>\n";
  points_block(o, xyz);
  lines_block(o, conn, offsets);
  o.write(path);
}

namespace {

// The networks as one PolyData; with `labelled`, point and cell arrays "Label" and branch ids
// made unique across the networks (each network's ids moved past the previous one's).
void write_networks_vtp(const std::filesystem::path& path, const std::vector<std::pair<std::int64_t, const Network*>>& nets,
                        bool labelled) {
  std::vector<double> xyz, radius, abscissa, normals, tangents, conn, offsets, bid, pid, len, plabel, clabel;
  std::size_t points = 0, cells = 0;
  // Sized once: a folder of thousands of labels has millions of samples.
  std::size_t n_samples = 0, n_branches = 0;
  for (const auto& [label, net] : nets)
    for (const NetworkBranch& b : net->branches) n_samples += b.line.samples.size(), ++n_branches;
  for (auto* v : {&radius, &abscissa, &conn, &plabel}) v->reserve(n_samples);
  for (auto* v : {&xyz, &normals, &tangents}) v->reserve(3 * n_samples);
  for (auto* v : {&offsets, &bid, &pid, &len, &clabel}) v->reserve(n_branches);
  int first_id = 0;
  for (const auto& [label, net] : nets) {
    int top = -1;
    for (const NetworkBranch& b : net->branches) {
      for (const PathSample& s : b.line.samples) {
        xyz.insert(xyz.end(), {s.world.x(), s.world.y(), s.world.z()});
        radius.push_back(s.radius_mm);
        abscissa.push_back(b.abscissa0 + s.s_mm);
        normals.insert(normals.end(), {s.up.x(), s.up.y(), s.up.z()});
        tangents.insert(tangents.end(), {s.forward.x(), s.forward.y(), s.forward.z()});
        conn.push_back(double(points++));
        plabel.push_back(double(label));
      }
      offsets.push_back(double(conn.size()));
      bid.push_back(first_id + b.id), pid.push_back(b.parent < 0 ? -1 : first_id + b.parent), len.push_back(b.line.length_mm);
      clabel.push_back(double(label));
      top = std::max(top, b.id);
      ++cells;
    }
    first_id += top + 1;
  }
  Vtp o;
  o.blob.reserve((16 * n_samples + 6 * n_branches) * 8 + 16 * 16);
  o << vtp_head(points, cells);
  o << "      <PointData Scalars=\"Radius\" Normals=\"ParallelTransportNormals\">\n";
  data_array(o, "Float64", "Radius", 1, radius);
  data_array(o, "Float64", "MaximumInscribedSphereRadius", 1, radius);
  data_array(o, "Float64", "Abscissa", 1, abscissa);
  data_array(o, "Float64", "Abscissas", 1, abscissa);
  data_array(o, "Float64", "ParallelTransportNormals", 3, normals);
  data_array(o, "Float64", "FrenetTangent", 3, tangents);
  if (labelled) data_array(o, "Int64", "Label", 1, plabel);
  o << "      </PointData>\n      <CellData Scalars=\"BranchId\">\n";
  data_array(o, "Int64", "BranchId", 1, bid);
  data_array(o, "Int64", "ParentBranchId", 1, pid);
  data_array(o, "Float64", "Length", 1, len);
  if (labelled) data_array(o, "Int64", "Label", 1, clabel);
  o << "      </CellData>\n";
  points_block(o, xyz);
  lines_block(o, conn, offsets);
  o.write(path);
}

}  // namespace

void write_network_vtp(const std::filesystem::path& path, const Network& net) {
  write_networks_vtp(path, {{0, &net}}, false);
}

void write_label_networks_vtp(const std::filesystem::path& path, const std::vector<std::pair<std::int64_t, Network>>& nets) {
  std::vector<std::pair<std::int64_t, const Network*>> list;
  for (const auto& [label, net] : nets) list.push_back({label, &net});
  write_networks_vtp(path, list, true);
}

void write_branches_csv(const std::filesystem::path& path, const Network& net) {
  std::ostringstream o;
  o << "id,parent,length_mm,radius_mean_mm,radius_min_mm,radius_max_mm,curvature_per_mm,tortuosity,"
       "start_x_mm,start_y_mm,start_z_mm,end_x_mm,end_y_mm,end_z_mm\n";
  for (const NetworkBranch& b : net.branches) {
    const Centerline& c = b.line;
    const Vec3 a = c.samples.front().world, e = c.samples.back().world;
    o << b.id << "," << b.parent << "," << num(c.length_mm) << "," << num(c.mean_radius_mm) << "," << num(c.min_radius_mm)
      << "," << num(c.max_radius_mm) << "," << num(c.mean_curvature) << "," << num(c.tortuosity()) << "," << num(a.x())
      << "," << num(a.y()) << "," << num(a.z()) << "," << num(e.x()) << "," << num(e.y()) << "," << num(e.z()) << "\n";
  }
  write_text_file(path, o.str());
}

void write_markups(const std::filesystem::path& path, const Network& net) {
  if (net.branches.empty()) throw InvalidData("the tree has no branch (a single node): nothing to write as a curve");
  nlohmann::json markups = nlohmann::json::array();
  for (const NetworkBranch& b : net.branches) {
    nlohmann::json cps = nlohmann::json::array();
    int k = 0;
    for (const PathSample& s : b.line.samples) {
      ++k;
      const Vec3 r = s.forward.cross(s.up);
      cps.push_back({{"id", std::to_string(k)},
                     {"label", "branch_" + std::to_string(b.id) + "-" + std::to_string(k)},
                     {"position", {s.world.x(), s.world.y(), s.world.z()}},
                     {"orientation", {r.x(), s.up.x(), s.forward.x(), r.y(), s.up.y(), s.forward.y(), r.z(), s.up.z(), s.forward.z()}},
                     {"selected", true},
                     {"locked", false},
                     {"visibility", true},
                     {"positionStatus", "defined"}});
    }
    markups.push_back({{"type", "Curve"},
                       {"coordinateSystem", "LPS"},
                       {"coordinateUnits", "mm"},
                       {"locked", false},
                       {"fixedNumberOfControlPoints", false},
                       {"labelFormat", "branch_" + std::to_string(b.id) + "-%d"},
                       {"lastUsedControlPointNumber", k},
                       {"name", "branch_" + std::to_string(b.id)},
                       {"controlPoints", cps},
                       {"measurements",
                        {{{"name", "length"}, {"enabled", true}, {"value", b.line.length_mm}, {"units", "mm"}, {"printFormat", "%-#4.4g%s"}},
                         {{"name", "mean radius"}, {"enabled", true}, {"value", b.line.mean_radius_mm}, {"units", "mm"}, {"printFormat", "%-#4.4g%s"}}}}});
  }
  const nlohmann::json j = {
      {"@schema", "https://raw.githubusercontent.com/slicer/slicer/master/Modules/Loadable/Markups/Resources/Schema/markups-schema-v1.0.3.json#"},
      {"markups", markups}};
  write_text_file(path, j.dump(1) + "\n");
}

}  // namespace voxrig
