#pragma once
// The table the mesh backend hands back (core/plugin.hpp): libvoxrig_mesh.so, entry
// voxrig_mesh_surface, filled with voxrig::backend::mask_surface (backend_mesh.cpp), which
// edit/mesh.cpp's mask_surface forwards to once it has checked the options.
#include "voxrig/core/progress.hpp"
#include "voxrig/edit/mesh.hpp"

namespace voxrig::detail {

struct MeshTable {
  SurfaceMesh (*mask_surface)(const Mask&, const MeshOptions&, Progress&);
};

}  // namespace voxrig::detail

namespace voxrig::backend {
/// mask_surface() of edit/mesh.hpp, its options already checked.
SurfaceMesh mask_surface(const Mask& mask, const MeshOptions& opt, Progress& progress);
}  // namespace voxrig::backend
