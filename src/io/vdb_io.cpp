// OpenVDB files: forwarded to the OpenVDB backend (backend_openvdb.cpp, libvoxrig_openvdb.so),
// loaded the first time a .vdb file is read or written.
#include "voxrig/io/vdb_io.hpp"

#include "backends.hpp"

namespace voxrig {

AnyGrid read_vdb(const std::filesystem::path& path) { return detail::vdb_backend().read(path); }

void write_vdb(const std::filesystem::path& staged, const AnyGrid& v) { detail::vdb_backend().write(staged, v); }

std::uintmax_t vdb_mask_bytes(const Mask& mask) { return detail::vdb_backend().mask_bytes(mask); }

void write_vdb_grids(const std::filesystem::path& path, const std::vector<VdbGrid>& grids) {
  detail::vdb_backend().write_grids(path, grids);
}

}  // namespace voxrig
