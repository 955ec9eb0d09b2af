// OpenVDB backend: a float fog-volume grid named "density", background 0, the grid's geometry
// as a linear index-to-world transform (voxel size = spacing), so Blender and vdb_view place it.
#include <openvdb/openvdb.h>
#include <openvdb/tools/Dense.h>

#include <array>
#include <cctype>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <cstdint>
#include <limits>


#include "voxrig/core/atomic_file.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/core/memory.hpp"
#include "voxrig/io/vdb_io.hpp"
#include "backends.hpp"
#include "vdb_common.hpp"
#include "vdb_walk.hpp"

namespace fs = std::filesystem;

namespace voxrig::backend {

namespace {

using detail::init_vdb;

// OpenVDB stamps every file with a random UUID (36 ASCII characters after the 21-byte header
// start), so two writes of one grid differ. Replace it by one derived from the rest of the file
// (two FNV-1a hashes, RFC 9562 version 8 "custom"): the same volume gives the same bytes, and
// different files still get different UUIDs.
void make_uuid_deterministic(const fs::path& path) {
  std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  constexpr std::size_t at = 21, n = 36;
  if (bytes.size() < at + n) return;
  for (std::size_t i = 0; i < n; ++i) {
    const char c = bytes[at + i];
    const bool dash = i == 8 || i == 13 || i == 18 || i == 23;
    if (dash ? c != '-' : !std::isxdigit(static_cast<unsigned char>(c))) return;  // not the layout we know
  }
  std::uint64_t h[2] = {0xcbf29ce484222325ull, 0x84222325cbf29ce4ull};
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    if (i >= at && i < at + n) continue;
    for (auto& x : h) x = (x ^ static_cast<unsigned char>(bytes[i])) * 0x100000001b3ull;
  }
  unsigned char u[16];
  for (int i = 0; i < 8; ++i) u[i] = std::uint8_t(h[0] >> (8 * i)), u[8 + i] = std::uint8_t(h[1] >> (8 * i));
  u[6] = std::uint8_t((u[6] & 0x0f) | 0x80);  // version 8
  u[8] = std::uint8_t((u[8] & 0x3f) | 0x80);  // variant 10
  char text[37];
  std::snprintf(text, sizeof text, "%02x%02x%02x%02x-%02x%02x-%02x%02x-%02x%02x-%02x%02x%02x%02x%02x%02x", u[0], u[1], u[2],
                u[3], u[4], u[5], u[6], u[7], u[8], u[9], u[10], u[11], u[12], u[13], u[14], u[15]);
  f.clear();
  f.seekp(std::streamoff(at));
  f.write(text, std::streamsize(n));
  if (!f) throw IoError("cannot write '" + path.filename().string() + "'");
}

}  // namespace

namespace {

openvdb::FloatGrid::Ptr float_grid(const std::string& name, const AnyGrid& v, const Mask* active) {
  const Geometry& g = geometry_of(v);
  auto grid = openvdb::FloatGrid::create(0.0f);
  grid->setName(name);
  grid->setGridClass(openvdb::GRID_FOG_VOLUME);
  grid->setTransform(detail::vdb_transform(g));
  grid->insertMeta("voxrig_dims", openvdb::Vec3IMetadata(openvdb::Vec3i(g.dims[0], g.dims[1], g.dims[2])));
  std::visit(
      [&](const auto& src) {
        auto acc = grid->getAccessor();
        for (int k = 0; k < g.dims[2]; ++k)
          for (int j = 0; j < g.dims[1]; ++j) {
            const auto* row = &src(0, j, k);
            if (active) {
              const auto* on = &(*active)(0, j, k);
              for (int i = 0; i < g.dims[0]; ++i)
                if (on[i] != 0) acc.setValue(openvdb::Coord(i, j, k), float(row[i]));
            } else {
              for (int i = 0; i < g.dims[0]; ++i)
                if (row[i] != 0) acc.setValue(openvdb::Coord(i, j, k), float(row[i]));
            }
          }
      },
      v);
  return grid;
}

void write_grids(const fs::path& staged, const openvdb::GridPtrVec& grids) {
  try {
    openvdb::io::File file(staged.string());
    file.setCompression(openvdb::io::COMPRESS_BLOSC);
    file.write(grids);
    file.close();
  } catch (const std::exception& e) {
    // Blosc may be missing in a build; fall back to zip.
    try {
      openvdb::io::File file(staged.string());
      file.setCompression(openvdb::io::COMPRESS_ZIP);
      file.write(grids);
      file.close();
    } catch (const std::exception& e2) {
      throw IoError("cannot write '" + staged.filename().string() + "': " + e2.what());
    }
  }
  make_uuid_deterministic(staged);
}

}  // namespace

namespace {

// OpenVDB's message in voxrig's words, on one line: "RuntimeError: Expected to decompress 2048
// bytes, got -1 bytes" becomes "a compressed block is corrupt (2048 bytes expected)".
std::string vdb_reason(const std::exception& e) {
  std::string m = e.what();
  for (char& c : m)
    if (c == '\n' || c == '\r' || c == '\t') c = ' ';
  // Its exception class names ("RuntimeError: ", "IoError: ", ...) say nothing to a user.
  if (const auto colon = m.find("Error: "); colon != std::string::npos && colon < 24 &&
                                            m.find_first_of(" ", 0) >= colon)
    m = m.substr(colon + 7);
  if (m.rfind("Expected to decompress ", 0) == 0) {
    const std::string n = m.substr(23, m.find(' ', 23) - 23);
    return "a compressed block is corrupt (" + n + " bytes expected, none could be decompressed)";
  }
  if (m.find("nearly singular matrix") != std::string::npos) return "its transform is singular (a voxel of zero size)";
  if (m.size() > 200) m = m.substr(0, 200) + "...";
  return m.empty() ? "OpenVDB gave no reason" : m;
}

}  // namespace

void write_vdb(const fs::path& staged, const AnyGrid& v) {
  init_vdb();
  write_grids(staged, {float_grid("density", v, nullptr)});
}

void write_vdb_grids(const fs::path& path, const std::vector<VdbGrid>& grids) {
  if (grids.empty()) throw InvalidArgument("a VDB file needs at least one grid");
  const Geometry& g0 = geometry_of(*grids.front().grid);
  g0.validate();
  for (std::size_t i = 0; i < grids.size(); ++i) {
    const VdbGrid& e = grids[i];
    if (e.name.empty()) throw InvalidArgument("VDB grid " + std::to_string(i) + " has no name");
    for (std::size_t j = 0; j < i; ++j)
      if (grids[j].name == e.name) throw InvalidArgument("two VDB grids are named '" + e.name + "'");
    if (geometry_of(*e.grid) != g0)
      throw InvalidArgument("VDB grid '" + e.name + "' is not on the grid of '" + grids.front().name + "' (dims, spacing, origin, direction)");
    if (e.active && e.active->geometry() != g0)
      throw InvalidArgument("the active voxels of VDB grid '" + e.name + "' are not on its grid");
  }
  if (format_from_path(path) != VolumeFormat::vdb) throw InvalidArgument("'" + path.string() + "': several grids go into a .vdb file only");
  init_vdb();
  openvdb::GridPtrVec out;
  for (const VdbGrid& e : grids) out.push_back(float_grid(e.name, *e.grid, e.active));
  AtomicOutput staged(path);
  write_grids(staged.path(), out);
  staged.commit();
}

AnyGrid read_vdb(const fs::path& path) {
  init_vdb();
  const std::string p = path.string();
  auto unreadable = [&](const std::exception& e) { return InvalidData("'" + p + "': not a readable VDB file: " + vdb_reason(e)); };
  // Every length, count and flag on the way to the grid's voxels is checked before OpenVDB reads
  // them, and the tree's memory against the budget (see vdb_walk.hpp): OpenVDB trusts its files.
  const detail::VdbGridPlan plan = detail::walk_vdb(path);
  openvdb::FloatGrid::Ptr grid;
  try {
    openvdb::io::File file(p);
    // Without delayed loading: OpenVDB would otherwise read (and decompress) leaf buffers later,
    // from the worker threads of copyToDense, where a corrupt block crashed the process instead of
    // throwing here (found by fuzzing). Only the walked grid is read.
    file.open(/*delayLoad=*/false);
    grid = openvdb::gridPtrCast<openvdb::FloatGrid>(file.readGrid(plan.name));
    file.close();
  } catch (const openvdb::IoError& e) {
    throw InvalidData("'" + p + "': not a readable VDB file");
  } catch (const std::exception& e) {
    throw unreadable(e);
  }
  // OpenVDB may still throw while its grid is turned into ours (an affine map from a singular
  // matrix throws ArithmeticError: found by fuzzing); voxrig's own errors pass through.
  try {
    if (!grid) throw InvalidData("'" + p + "': holds no float grid");
    if (!grid->transform().isLinear()) throw InvalidData("'" + p + "': the grid's transform is not linear");

    // The box: voxrig's own files say their dims; any other file (Blender's, houdini's) is read
    // over its active voxels' bounding box.
    openvdb::CoordBBox box;
    if (auto meta = grid->getMetadata<openvdb::Vec3IMetadata>("voxrig_dims")) {
      const auto d = meta->value();
      if (d.x() <= 0 || d.y() <= 0 || d.z() <= 0)
        throw InvalidData("'" + p + "': voxrig_dims " + std::to_string(d.x()) + "x" + std::to_string(d.y()) + "x" +
                          std::to_string(d.z()) + " is not a size");
      box = openvdb::CoordBBox(openvdb::Coord(0, 0, 0), openvdb::Coord(d.x() - 1, d.y() - 1, d.z() - 1));
    } else {
      box = grid->evalActiveVoxelBoundingBox();
      if (box.empty()) throw InvalidData("'" + p + "': the grid has no active voxels and no size");
    }
    const openvdb::Coord lo = box.min();
    const std::array<std::int64_t, 3> ext = {std::int64_t(box.max().x()) - lo.x() + 1, std::int64_t(box.max().y()) - lo.y() + 1,
                                             std::int64_t(box.max().z()) - lo.z() + 1};
    if (ext[0] > std::numeric_limits<int>::max() || ext[1] > std::numeric_limits<int>::max() || ext[2] > std::numeric_limits<int>::max())
      throw InvalidData("'" + p + "': the grid's extent does not fit an int");
    check_memory(grid_bytes(ext[0], ext[1], ext[2], sizeof(float)), "'" + p + "': a " + std::to_string(ext[0]) + "x" + std::to_string(ext[1]) + "x" + std::to_string(ext[2]) + " float volume");
    // Geometry from the linear map: columns are direction * spacing.
    const openvdb::math::Mat4d vm = grid->transform().baseMap()->getAffineMap()->getMat4();
    Geometry g;
    g.dims = {int(ext[0]), int(ext[1]), int(ext[2])};
    for (int c = 0; c < 3; ++c) {
      const Vec3 col(vm(c, 0), vm(c, 1), vm(c, 2));
      const double s = col.norm();
      if (!(s > 0)) throw InvalidData("'" + p + "': degenerate voxel size");
      g.spacing[std::size_t(c)] = s;
      for (int r = 0; r < 3; ++r) g.direction[std::size_t(3 * r + c)] = col[r] / s;
    }
    const openvdb::Vec3d o = grid->transform().indexToWorld(lo);
    g.origin = {o.x(), o.y(), o.z()};
    g.validate();  // before the allocation: a box of more than 4e9 voxels was filled, then refused
    Grid<float> out(g, 0.0f);
    // OpenVDB fills the clipped box tile by tile (a tile is one value, not its voxels one by one);
    // LayoutXYZ is x fastest, as our grids are. Inactive voxels read as the grid's background.
    openvdb::tools::Dense<float, openvdb::tools::LayoutXYZ> dense(box, out.data());
    try {
      openvdb::tools::copyToDense(*grid, dense);
    } catch (const std::exception& e) {
      throw unreadable(e);
    }
    return out;
  } catch (const openvdb::Exception& e) {
    throw unreadable(e);
  }
}

std::uintmax_t vdb_mask_bytes(const Mask& mask) {
  init_vdb();
  const Geometry& g = mask.geometry();
  auto grid = openvdb::BoolGrid::create(false);
  grid->setTransform(detail::vdb_transform(g));
  auto acc = grid->getAccessor();
  for (int k = 0; k < g.dims[2]; ++k)
    for (int j = 0; j < g.dims[1]; ++j) {
      const auto* row = &mask(0, j, k);
      for (int i = 0; i < g.dims[0]; ++i)
        if (row[i]) acc.setValueOn(openvdb::Coord(i, j, k), true);
    }
  grid->pruneGrid();
  const fs::path p = fs::temp_directory_path() /
                     ("voxrig-vdb-size-" + std::to_string(reinterpret_cast<std::uintptr_t>(grid.get())) + ".vdb");
  try {
    openvdb::io::File file(p.string());
    file.setCompression(openvdb::io::COMPRESS_ZIP | openvdb::io::COMPRESS_ACTIVE_MASK);
    file.write({grid});
    file.close();
  } catch (const std::exception& e) {
    std::error_code ec;
    fs::remove(p, ec);
    throw IoError(std::string("cannot write a temporary .vdb: ") + e.what());
  }
  const auto n = fs::file_size(p);
  fs::remove(p);
  return n;
}

}  // namespace voxrig::backend

// The backend's entry (core/plugin.hpp): the table io/vdb_io.cpp forwards to.
extern "C" const void* voxrig_openvdb_io() {
  static const voxrig::detail::VdbTable table{&voxrig::backend::read_vdb, &voxrig::backend::write_vdb,
                                              &voxrig::backend::vdb_mask_bytes, &voxrig::backend::write_vdb_grids};
  return &table;
}
