// The editor's surface meshes: the options' check and the wire encoding here, the meshing
// forwarded to the OpenVDB backend (backend_mesh.cpp, libvoxrig_mesh.so), loaded the first time
// a mesh is made.
#include "voxrig/edit/mesh.hpp"

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>

#include "mesh_backend.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/core/plugin.hpp"

namespace voxrig {

void MeshOptions::validate() const {
  if (smoothing < 0 || smoothing > 20) throw InvalidArgument("mesh smoothing must be 0..20 rounds");
  if (!(adaptivity >= 0 && adaptivity <= 1)) throw InvalidArgument("mesh adaptivity must be in [0, 1]");
}

SurfaceMesh mask_surface(const Mask& mask, const MeshOptions& opt, Progress& progress) {
  opt.validate();
  return backend_functions<detail::MeshTable>("mesh", "mesh_surface").mask_surface(mask, opt, progress);
}

std::string encode_mesh(const SurfaceMesh& m) {
  std::array<float, 3> lo{0, 0, 0}, hi{0, 0, 0};
  if (!m.vertices.empty()) {
    lo = hi = m.vertices[0];
    for (const auto& v : m.vertices)
      for (int a = 0; a < 3; ++a) lo[a] = std::min(lo[a], v[a]), hi[a] = std::max(hi[a], v[a]);
  }
  const std::uint32_t nv = std::uint32_t(m.vertices.size()), nt = std::uint32_t(m.triangles.size());
  const std::size_t pos_bytes = std::size_t(nv) * 6, pad = (4 - pos_bytes % 4) % 4;
  std::string out(4 + 8 + 24 + pos_bytes + pad + std::size_t(nt) * 12, '\0');
  char* p = out.data();
  auto put = [&p](const void* src, std::size_t n) {
    std::memcpy(p, src, n);  // x86-64 and ARM64 are little-endian, as the format is
    p += n;
  };
  put("VXM1", 4);
  put(&nv, 4);
  put(&nt, 4);
  put(lo.data(), 12);
  put(hi.data(), 12);
  for (const auto& v : m.vertices) {
    std::uint16_t q[3];
    for (int a = 0; a < 3; ++a) {
      const float ext = hi[a] - lo[a];
      const double t = ext > 0 ? double(v[a] - lo[a]) / ext : 0.0;
      q[a] = std::uint16_t(std::clamp(t, 0.0, 1.0) * 65535.0 + 0.5);
    }
    put(q, 6);
  }
  p += pad;
  for (const auto& t : m.triangles) put(t.data(), 12);
  return out;
}

}  // namespace voxrig
