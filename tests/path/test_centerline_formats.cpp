// SWC, VTP, markups, CSV and the camera glb, read back by small independent parsers.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "path_fixtures.hpp"
#include "testing.hpp"
#include "voxrig/path/centerline_formats.hpp"
#include "voxrig/path/path_io.hpp"
#include "voxrig/skeleton/thinness.hpp"

using namespace voxrig;
namespace fs = std::filesystem;

using fixtures::slurp;
using fixtures::y_tree;

TEST(CenterlineFormats, SwcHasOneRootParentsFirstAndWorldRadii) {
  const SkeletonTree t = y_tree();
  const fixtures::TempDir d("centerline");
  write_swc(d / "t.swc", t);
  std::istringstream in(slurp(d / "t.swc"));
  std::string line;
  int roots = 0;
  long expect_id = 1;
  std::map<long, int> seen;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream l(line);
    long id, type, parent;
    double x, y, z, r;
    ASSERT_TRUE(l >> id >> type >> x >> y >> z >> r >> parent) << line;
    EXPECT_EQ(id, expect_id++);
    if (parent == -1) ++roots;
    else EXPECT_TRUE(seen.count(parent)) << "parent " << parent << " after child " << id;
    seen[id] = 1;
    const TreeNode& n = t.nodes[std::size_t(id - 1)];
    const Vec3 w = t.grid.index_to_world(n.position);
    EXPECT_NEAR(x, w.x(), 1e-6);
    EXPECT_NEAR(y, w.y(), 1e-6);
    EXPECT_NEAR(z, w.z(), 1e-6);
    EXPECT_NEAR(r, n.dt * 0.5 / 3, 1e-6);  // chamfer units x spacing / 3
  }
  EXPECT_EQ(roots, 1);
  EXPECT_EQ(std::size_t(expect_id - 1), t.nodes.size());
}

TEST(CenterlineFormats, NetworkVtpCsvAndMarkupsAgree) {
  const SkeletonTree t = y_tree();
  const Network net = centerline_network(t);
  ASSERT_EQ(net.branches.size(), 3u);
  const fixtures::TempDir d("centerline");
  write_network_vtp(d / "n.vtp", net);
  const std::string vtp = slurp(d / "n.vtp");
  for (const char* name : {"Radius", "MaximumInscribedSphereRadius", "Abscissa", "ParallelTransportNormals", "BranchId"})
    EXPECT_NE(vtp.find("Name=\"" + std::string(name) + "\""), std::string::npos) << name;
  EXPECT_NE(vtp.find("NumberOfLines=\"3\""), std::string::npos);
  write_branches_csv(d / "b.csv", net);
  std::istringstream csv(slurp(d / "b.csv"));
  std::string head, row;
  std::getline(csv, head);
  EXPECT_EQ(head.rfind("id,parent,length_mm,radius_mean_mm,radius_min_mm,radius_max_mm,curvature_per_mm,tortuosity", 0), 0u);
  int rows = 0;
  while (std::getline(csv, row)) {
    double len = std::stod(row.substr(row.find(',', row.find(',') + 1) + 1));
    EXPECT_NEAR(len, net.branches[std::size_t(rows)].line.length_mm, 1e-6);
    ++rows;
  }
  EXPECT_EQ(rows, 3);
  write_markups(d / "c.mrk.json", net);
  const auto j = nlohmann::json::parse(slurp(d / "c.mrk.json"));
  ASSERT_EQ(j["markups"].size(), 3u);
  for (std::size_t b = 0; b < 3; ++b) {
    const auto& mk = j["markups"][b];
    EXPECT_EQ(mk["type"], "Curve");
    EXPECT_EQ(mk["coordinateSystem"], "LPS");
    EXPECT_EQ(mk["controlPoints"].size(), net.branches[b].line.samples.size());
    const auto& p0 = mk["controlPoints"][0]["position"];
    EXPECT_NEAR(p0[0].get<double>(), net.branches[b].line.samples[0].world.x(), 1e-9);
  }
  write_graph(d / "g.json", t, net);
  const auto g = nlohmann::json::parse(slurp(d / "g.json"));
  EXPECT_EQ(g["format"], "voxrig-graph");
  EXPECT_EQ(g["edges"].size(), 3u);
  EXPECT_EQ(g["vertices"].size(), 4u);
}

