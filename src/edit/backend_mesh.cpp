// OpenVDB backend of the editor's surface meshes (libvoxrig_mesh.so, core/plugin.hpp): the
// mask's blocks as a fog volume, OpenVDB's volume-to-mesh, Taubin smoothing, world coordinates.
#include "voxrig/edit/mesh.hpp"
#include "mesh_backend.hpp"
#include "vdb_common.hpp"

#include <Eigen/LU>
#include <openvdb/openvdb.h>
#include <openvdb/tools/VolumeToMesh.h>

#include <algorithm>
#include <cstring>

#include "voxrig/core/error.hpp"

namespace voxrig::backend {

namespace {

// A mask's data and strides, for the passes below.
struct MaskView {
  const std::uint8_t* m;
  Index3 d;
  std::size_t sx, sy, sz;
  explicit MaskView(const Mask& mask)
      : m(mask.data()), d(mask.geometry().dims), sx(1), sy(std::size_t(d[0])), sz(sy * std::size_t(d[1])) {}
};

// The object's bounding box [lo, hi] (hi[2] < 0 when it is empty), found a machine word at a time
// (objects are often a small part of their grid: a trachea in 512x512x181).
std::array<Index3, 2> object_box(const MaskView& v, Progress& progress) {
  const std::uint8_t* m = v.m;
  const Index3& d = v.d;
  const std::size_t sy = v.sy, sz = v.sz;
  auto any = [](const std::uint8_t* p, std::size_t n) {
    std::uint64_t acc = 0;
    std::size_t i = 0;
    for (; i + 8 <= n; i += 8) {
      std::uint64_t w;
      std::memcpy(&w, p + i, 8);
      acc |= w;
    }
    for (; i < n; ++i) acc |= p[i];
    return acc != 0;
  };
  Index3 lo{d[0], d[1], d[2]}, hi{-1, -1, -1};
  for (int k = 0; k < d[2]; ++k) {
    progress.check();
    if (!any(m + std::size_t(k) * sz, sz)) continue;
    lo[2] = std::min(lo[2], k), hi[2] = k;
    for (int j = 0; j < d[1]; ++j) {
      const std::uint8_t* row = m + std::size_t(j) * sy + std::size_t(k) * sz;
      if (!any(row, sy)) continue;
      lo[1] = std::min(lo[1], j), hi[1] = std::max(hi[1], j);
      int i0 = 0, i1 = d[0] - 1;
      while (!row[i0]) ++i0;
      while (!row[i1]) --i1;
      lo[0] = std::min(lo[0], i0), hi[0] = std::max(hi[0], i1);
    }
  }
  return {lo, hi};
}

// Boundary faces (an object voxel beside background or the grid's edge) in the box: marching
// cubes makes about two triangles of each, so they say how coarse the mesh must be to fit the
// budget.
std::size_t boundary_faces_in(const MaskView& v, const Index3& lo, const Index3& hi, Progress& progress) {
  const std::uint8_t* m = v.m;
  const Index3& d = v.d;
  const std::size_t sx = v.sx, sy = v.sy, sz = v.sz;
  std::size_t faces = 0;
  for (int k = lo[2]; k <= hi[2]; ++k) {
    progress.check();
    for (int j = lo[1]; j <= hi[1]; ++j)
      for (int i = lo[0]; i <= hi[0]; ++i) {
        const std::size_t o = std::size_t(i) * sx + std::size_t(j) * sy + std::size_t(k) * sz;
        if (!m[o]) continue;
        faces += (i == 0 || !m[o - sx]) + (i == d[0] - 1 || !m[o + sx]) + (j == 0 || !m[o - sy]) +
                 (j == d[1] - 1 || !m[o + sy]) + (k == 0 || !m[o - sz]) + (k == d[2] - 1 || !m[o + sz]);
      }
  }
  return faces;
}

// The field marching cubes polygonises at 0.5, inside below: 1 - the object's share of each
// stride^3 block (0 inside, 1 outside at stride 1), on a sparse grid whose background is 1.
openvdb::FloatGrid::Ptr block_field(const MaskView& v, const Index3& lo, const Index3& hi, int stride, Progress& progress) {
  const std::uint8_t* m = v.m;
  const std::size_t sy = v.sy, sz = v.sz;
  openvdb::FloatGrid::Ptr fog = openvdb::FloatGrid::create(1.0f);
  {
    // Blocks are aligned to the grid's origin, so the same voxels always share a block.
    const Index3 c0{lo[0] / stride, lo[1] / stride, lo[2] / stride}, c1{hi[0] / stride, hi[1] / stride, hi[2] / stride};
    const std::size_t cw = std::size_t(c1[0] - c0[0] + 1);
    std::vector<std::uint16_t> share(cw * std::size_t(c1[1] - c0[1] + 1));
    auto acc = fog->getAccessor();
    const float cell = float(stride * stride * stride);
    for (int kc = c0[2]; kc <= c1[2]; ++kc) {
      progress.check();
      std::fill(share.begin(), share.end(), std::uint16_t(0));
      for (int k = std::max(lo[2], kc * stride); k <= std::min(hi[2], (kc + 1) * stride - 1); ++k)
        for (int j = lo[1]; j <= hi[1]; ++j) {
          const std::uint8_t* row = m + std::size_t(j) * sy + std::size_t(k) * sz;
          std::uint16_t* out_row = share.data() + std::size_t(j / stride - c0[1]) * cw;
          for (int i = lo[0]; i <= hi[0]; ++i) out_row[i / stride - c0[0]] += row[i] != 0;
        }
      for (int jc = c0[1]; jc <= c1[1]; ++jc)
        for (int ic = c0[0]; ic <= c1[0]; ++ic)
          if (const std::uint16_t n = share[std::size_t(ic - c0[0]) + std::size_t(jc - c0[1]) * cw])
            acc.setValueOn(openvdb::Coord(ic, jc, kc), 1.0f - float(n) / cell);
    }
  }
  return fog;
}

// Taubin's lambda|mu smoothing over the triangle edges (each edge counted from both of its
// triangles, the same weight for all): rounds the voxel stairs off without shrinking.
void taubin_smooth(std::vector<openvdb::Vec3s>& points, const std::vector<openvdb::Vec3I>& tris,
                   const std::vector<openvdb::Vec4I>& quads, int rounds, Progress& progress) {
  const std::size_t n = points.size();
  std::vector<openvdb::Vec3f> sum(n);
  std::vector<float> count(n);
  auto pass = [&](float f) {
    std::fill(sum.begin(), sum.end(), openvdb::Vec3f(0.0f));
    std::fill(count.begin(), count.end(), 0.0f);
    auto edge = [&](unsigned a, unsigned b) {
      sum[a] += points[b], sum[b] += points[a];
      count[a] += 1, count[b] += 1;
    };
    for (const auto& t : tris) edge(t[0], t[1]), edge(t[1], t[2]), edge(t[2], t[0]);
    for (const auto& q : quads) edge(q[0], q[1]), edge(q[1], q[2]), edge(q[2], q[3]), edge(q[3], q[0]);
    for (std::size_t i = 0; i < n; ++i)
      if (count[i] > 0) points[i] += f * (sum[i] / count[i] - points[i]);
  };
  for (int s = 0; s < rounds; ++s) {
    progress.check();
    pass(0.5f);
    pass(-0.53f);
  }
}

// The mesh in world mm, from OpenVDB's index-space polygons (wound counter-clockwise seen from
// outside; a left-handed direction matrix mirrors them, so they are turned to keep the normals
// outward).
void to_world(SurfaceMesh& out, const Geometry& g, const std::vector<openvdb::Vec3s>& points,
              const std::vector<openvdb::Vec3I>& tris, const std::vector<openvdb::Vec4I>& quads) {
  const auto xf = detail::vdb_transform(g);
  out.vertices.reserve(points.size());
  for (const auto& p : points) {
    const openvdb::Vec3d w = xf->indexToWorld(openvdb::Vec3d(p));
    out.vertices.push_back({float(w.x()), float(w.y()), float(w.z())});
  }
  // A left-handed direction matrix mirrors the mesh: keep the normals outward.
  const bool mirrored = g.index_to_world_matrix().topLeftCorner<3, 3>().determinant() < 0;
  auto tri = [&](std::uint32_t a, std::uint32_t b, std::uint32_t c) {
    if (mirrored) out.triangles.push_back({a, c, b});
    else out.triangles.push_back({a, b, c});
  };
  out.triangles.reserve(tris.size() + 2 * quads.size());
  for (const auto& t : tris) tri(t[0], t[1], t[2]);
  for (const auto& q : quads) {
    tri(q[0], q[1], q[2]);
    tri(q[0], q[2], q[3]);
  }
}

}  // namespace

SurfaceMesh mask_surface(const Mask& mask, const MeshOptions& opt, Progress& progress) {
  detail::init_vdb();
  const Geometry& g = mask.geometry();
  progress.update("mesh", 0.0);
  const MaskView v(mask);
  const auto [lo, hi] = object_box(v, progress);
  SurfaceMesh out;
  if (hi[2] < 0) return out;
  const std::size_t faces = boundary_faces_in(v, lo, hi, progress);
  if (faces == 0) return out;
  int stride = 1;
  if (opt.max_triangles > 0)
    while (2.0 * double(faces) / double(stride * stride) > double(opt.max_triangles) && stride < 16) ++stride;
  progress.update("mesh", 0.3);
  const openvdb::FloatGrid::Ptr fog = block_field(v, lo, hi, stride, progress);
  std::vector<openvdb::Vec3s> points;
  std::vector<openvdb::Vec3I> tris;
  std::vector<openvdb::Vec4I> quads;
  openvdb::tools::volumeToMesh(*fog, points, tris, quads, 0.5, opt.adaptivity);
  // Block (I) centres in voxel indices: stride * I + (stride - 1) / 2.
  if (stride > 1)
    for (auto& p : points) p = p * float(stride) + openvdb::Vec3s(0.5f * float(stride - 1));
  progress.update("mesh", 0.7);
  if (opt.smoothing > 0) taubin_smooth(points, tris, quads, opt.smoothing, progress);
  progress.check();
  to_world(out, g, points, tris, quads);
  progress.update("mesh", 1.0);
  return out;
}

}  // namespace voxrig::backend

// The backend's entry (core/plugin.hpp): the table edit/mesh.cpp forwards to.
extern "C" const void* voxrig_mesh_surface() {
  static const voxrig::detail::MeshTable table{&voxrig::backend::mask_surface};
  return &table;
}
