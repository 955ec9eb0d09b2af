// The editor's surface mesh: closed, wound outward, holding the object's volume, and encoded for
// the page.
#include <gtest/gtest.h>

#include <cstring>

#include "testing.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/edit/mesh.hpp"
#include "voxrig/generate/shapes.hpp"

using namespace voxrig;

namespace {
double signed_volume(const SurfaceMesh& m) {
  double v = 0;
  for (const auto& t : m.triangles) {
    const auto& a = m.vertices[t[0]];
    const auto& b = m.vertices[t[1]];
    const auto& c = m.vertices[t[2]];
    v += (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) + a[2] * (b[0] * c[1] - b[1] * c[0])) / 6;
  }
  return v;
}
}  // namespace

TEST(MaskSurface, ClosedOutwardAndTheObjectsVolume) {
  const Mask m = generate_ellipsoid();
  // The marching-cubes surface, smoothed, and (a budget below its size) meshed on 2^3 blocks.
  const SurfaceMesh full = mask_surface(m);
  for (const MeshOptions& o : {MeshOptions{.smoothing = 0}, MeshOptions{.smoothing = 8},
                               MeshOptions{.max_triangles = full.triangles.size() / 3}}) {
    const int smoothing = o.smoothing;
    const SurfaceMesh s = mask_surface(m, o);
    if (o.max_triangles < full.triangles.size()) {
      EXPECT_LT(s.triangles.size(), full.triangles.size() / 3);
      EXPECT_GT(s.triangles.size(), full.triangles.size() / 6);
    }
    ASSERT_FALSE(s.triangles.empty());
    // Outward normals: a positive signed volume, within a few percent of the voxel count.
    const double v = signed_volume(s), n = double(count_nonzero(m));
    EXPECT_GT(v, 0.95 * n) << smoothing;
    EXPECT_LT(v, 1.05 * n) << smoothing;
    // Closed: every edge is shared by two triangles, once in each direction.
    std::map<std::pair<unsigned, unsigned>, int> e;
    for (const auto& t : s.triangles)
      for (int k = 0; k < 3; ++k) e[{t[k], t[(k + 1) % 3]}]++;
    for (const auto& [ab, c] : e) ASSERT_EQ(e.count({ab.second, ab.first}), 1u);
  }
}

TEST(MaskSurface, EncodedBytesDecodeToTheMesh) {
  const SurfaceMesh s = mask_surface(generate_ellipsoid());
  const std::string b = encode_mesh(s);
  ASSERT_EQ(b.substr(0, 4), "VXM1");
  std::uint32_t nv, nt;
  std::memcpy(&nv, b.data() + 4, 4);
  std::memcpy(&nt, b.data() + 8, 4);
  EXPECT_EQ(nv, s.vertices.size());
  EXPECT_EQ(nt, s.triangles.size());
  float lo[3], hi[3];
  std::memcpy(lo, b.data() + 12, 12);
  std::memcpy(hi, b.data() + 24, 12);
  const std::size_t off = 36 + nv * 6 + (nv * 6) % 4;
  EXPECT_EQ(b.size(), off + std::size_t(nt) * 12);
  for (std::size_t i = 0; i < nv; i += 101) {
    std::uint16_t q[3];
    std::memcpy(q, b.data() + 36 + 6 * i, 6);
    for (int a = 0; a < 3; ++a)
      EXPECT_NEAR(lo[a] + q[a] / 65535.0 * (hi[a] - lo[a]), s.vertices[i][a], (hi[a] - lo[a]) / 65535.0);
  }
  std::uint32_t last[3];
  std::memcpy(last, b.data() + off + (nt - 1) * 12, 12);
  EXPECT_EQ(last[2], s.triangles.back()[2]);
  // An empty mask is an empty mesh.
  EXPECT_TRUE(mask_surface(Mask(Geometry{.dims = {4, 4, 4}})).triangles.empty());
}
