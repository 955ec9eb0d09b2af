// Path and graph files: the contract fields of a centreline's JSON, the graph of a network, and
// what they write.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "path_fixtures.hpp"
#include "voxrig/path/centerline.hpp"
#include "voxrig/path/network.hpp"
#include "voxrig/path/path_io.hpp"

using namespace voxrig;
using fixtures::slurp;
using fixtures::y_tree;

TEST(CenterlineFormats, PathJsonCarriesTheContractFields) {
  const SkeletonTree t = y_tree();
  const auto e = longest_path_ends(t);
  const Centerline line = path_between(t, e[0], e[1]);
  const auto j = path_to_json(line, 0.5);
  EXPECT_EQ(j["format"], "voxrig-path");
  EXPECT_EQ(j["version"], 1);
  EXPECT_NEAR(j["length_mm"].get<double>(), line.length_mm, 1e-12);
  ASSERT_EQ(j["samples"].size(), line.samples.size());
  for (const char* k : {"index", "world", "radius_mm", "s_mm", "forward", "up"}) EXPECT_TRUE(j["samples"][0].contains(k)) << k;
}

TEST(PathIo, GraphListsTheNetworksVerticesAndBranchesAndTheFileIsIt) {
  const SkeletonTree t = y_tree();
  const Network net = centerline_network(t);
  const nlohmann::json j = graph_to_json(t, net);
  const fixtures::TempDir d("path_io");
  write_graph(d / "graph.json", t, net);
  EXPECT_EQ(nlohmann::json::parse(slurp(d / "graph.json")), j);
  write_path(d / "path.json", net.branches.front().line, 0.5);
  EXPECT_EQ(nlohmann::json::parse(slurp(d / "path.json")), path_to_json(net.branches.front().line, 0.5));
  EXPECT_EQ(j["format"], "voxrig-graph");
  ASSERT_EQ(j["vertices"].size(), net.vertices.size());
  ASSERT_EQ(j["edges"].size(), net.branches.size());
  for (std::size_t b = 0; b < net.branches.size(); ++b) {
    EXPECT_EQ(j["edges"][b]["parent"], net.branches[b].parent);
    EXPECT_DOUBLE_EQ(j["edges"][b]["length_mm"].get<double>(), net.branches[b].line.length_mm);
  }
  const double mm = t.metric.unit_mm(t.grid);
  for (std::size_t v = 0; v < net.vertices.size(); ++v)
    EXPECT_DOUBLE_EQ(j["vertices"][v]["radius_mm"].get<double>(), t.nodes[std::size_t(net.vertices[v].node)].dt * mm);
}
