#pragma once
// What the two OpenVDB backends (libvoxrig_openvdb.so: files; libvoxrig_mesh.so: the editor's
// meshes) share: OpenVDB's one-time initialisation and a grid's index-to-world transform.
#include <openvdb/openvdb.h>

#include <mutex>

#include "voxrig/core/grid.hpp"

namespace voxrig::detail {

inline void init_vdb() {
  static std::once_flag once;
  std::call_once(once, [] { openvdb::initialize(); });
}

/// The geometry's index-to-world matrix as OpenVDB's linear transform (voxel size = spacing).
inline openvdb::math::Transform::Ptr vdb_transform(const Geometry& g) {
  const Eigen::Matrix4d m = g.index_to_world_matrix();
  // OpenVDB multiplies row vectors (p' = p * M): store the transpose.
  openvdb::math::Mat4d vm;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) vm(r, c) = m(c, r);
  return openvdb::math::Transform::createLinearTransform(vm);
}

}  // namespace voxrig::detail
