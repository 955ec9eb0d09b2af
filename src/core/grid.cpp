#include "voxrig/core/grid.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>

#include "voxrig/core/error.hpp"
#include "voxrig/core/memory.hpp"

namespace voxrig {

namespace {
Eigen::Matrix3d dir_matrix(const Geometry& g) {
  Eigen::Matrix3d d;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) d(r, c) = g.direction[3 * r + c];
  return d;
}
}  // namespace

Vec3 Geometry::index_to_world(const Vec3& ijk) const {
  const Vec3 s(spacing[0], spacing[1], spacing[2]);
  return Vec3(origin[0], origin[1], origin[2]) + dir_matrix(*this) * s.cwiseProduct(ijk);
}

Vec3 Geometry::world_to_index(const Vec3& xyz) const {
  const Vec3 s(spacing[0], spacing[1], spacing[2]);
  const Vec3 local = dir_matrix(*this).inverse() * (xyz - Vec3(origin[0], origin[1], origin[2]));
  return local.cwiseQuotient(s);
}

Eigen::Matrix4d Geometry::index_to_world_matrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  const Eigen::Matrix3d d = dir_matrix(*this);
  for (int c = 0; c < 3; ++c) m.block<3, 1>(0, c) = d.col(c) * spacing[c];
  m.block<3, 1>(0, 3) = Vec3(origin[0], origin[1], origin[2]);
  return m;
}

void Geometry::validate() const {
  for (int a = 0; a < 3; ++a) {
    if (dims[a] <= 0) throw InvalidData("grid dimensions must be positive");
    if (!(spacing[a] > 0) || !std::isfinite(spacing[a]))
      throw InvalidData("grid spacing must be positive and finite");
    if (!std::isfinite(origin[a])) throw InvalidData("grid origin must be finite");
  }
  for (double v : direction)
    if (!std::isfinite(v)) throw InvalidData("grid direction must be finite");
  if (std::abs(dir_matrix(*this).determinant()) < 1e-6)
    throw InvalidData("grid direction matrix is singular");
  // 2^31 voxels is far beyond any volume this machine holds; it keeps int indices safe.
  if (double(dims[0]) * dims[1] * dims[2] > 4.0e9)
    throw InvalidData("a " + std::to_string(dims[0]) + "x" + std::to_string(dims[1]) + "x" + std::to_string(dims[2]) +
                      " grid has more than 4e9 voxels");
}

std::string_view to_string(VoxelType t) {
  switch (t) {
    case VoxelType::u8: return "uint8";
    case VoxelType::i8: return "int8";
    case VoxelType::u16: return "uint16";
    case VoxelType::i16: return "int16";
    case VoxelType::u32: return "uint32";
    case VoxelType::i32: return "int32";
    case VoxelType::f32: return "float32";
    case VoxelType::f64: return "float64";
  }
  return "?";
}

VoxelType parse_voxel_type(std::string_view n) {
  if (n == "uint8" || n == "u8" || n == "uchar") return VoxelType::u8;
  if (n == "int8" || n == "i8" || n == "char") return VoxelType::i8;
  if (n == "uint16" || n == "u16" || n == "ushort") return VoxelType::u16;
  if (n == "int16" || n == "i16" || n == "short") return VoxelType::i16;
  if (n == "uint32" || n == "u32" || n == "uint") return VoxelType::u32;
  if (n == "int32" || n == "i32" || n == "int") return VoxelType::i32;
  if (n == "float32" || n == "f32" || n == "float") return VoxelType::f32;
  if (n == "float64" || n == "f64" || n == "double") return VoxelType::f64;
  throw InvalidArgument("unknown voxel type '" + std::string(n) +
                        "' (use uint8, int8, uint16, int16, uint32, int32, float32, float64)");
}

std::size_t voxel_size(VoxelType t) {
  switch (t) {
    case VoxelType::u8:
    case VoxelType::i8: return 1;
    case VoxelType::u16:
    case VoxelType::i16: return 2;
    case VoxelType::u32:
    case VoxelType::i32:
    case VoxelType::f32: return 4;
    case VoxelType::f64: return 8;
  }
  return 0;
}

const Geometry& geometry_of(const AnyGrid& g) {
  return std::visit([](const auto& x) -> const Geometry& { return x.geometry(); }, g);
}

VoxelType type_of(const AnyGrid& g) {
  return std::visit([](const auto& x) { return std::decay_t<decltype(x)>::type; }, g);
}

AnyGrid make_grid(VoxelType t, const Geometry& g, bool zero) {
  // Said here with the volume's size and type; the allocator would refuse it anyway.
  check_memory(grid_bytes(g.dims[0], g.dims[1], g.dims[2], voxel_size(t)),
               "a " + std::to_string(g.dims[0]) + "x" + std::to_string(g.dims[1]) + "x" + std::to_string(g.dims[2]) + " " +
                   std::string(to_string(t)) + " volume");
  switch (t) {
    case VoxelType::u8: return zero ? Grid<std::uint8_t>(g) : Grid<std::uint8_t>(g, Grid<std::uint8_t>::Uninitialized{});
    case VoxelType::i8: return zero ? Grid<std::int8_t>(g) : Grid<std::int8_t>(g, Grid<std::int8_t>::Uninitialized{});
    case VoxelType::u16: return zero ? Grid<std::uint16_t>(g) : Grid<std::uint16_t>(g, Grid<std::uint16_t>::Uninitialized{});
    case VoxelType::i16: return zero ? Grid<std::int16_t>(g) : Grid<std::int16_t>(g, Grid<std::int16_t>::Uninitialized{});
    case VoxelType::u32: return zero ? Grid<std::uint32_t>(g) : Grid<std::uint32_t>(g, Grid<std::uint32_t>::Uninitialized{});
    case VoxelType::i32: return zero ? Grid<std::int32_t>(g) : Grid<std::int32_t>(g, Grid<std::int32_t>::Uninitialized{});
    case VoxelType::f32: return zero ? Grid<float>(g) : Grid<float>(g, Grid<float>::Uninitialized{});
    case VoxelType::f64: return zero ? Grid<double>(g) : Grid<double>(g, Grid<double>::Uninitialized{});
  }
  throw InvalidArgument("unknown voxel type");
}

template <class T>
Grid<T> convert(const AnyGrid& any) {
  return std::visit(
      [](const auto& src) {
        using S = typename std::decay_t<decltype(src)>::value_type;
        Grid<T> out(src.geometry());
        const S* in = src.data();
        T* o = out.data();
        const std::size_t n = src.size();
        if constexpr (std::is_same_v<S, T>) {
          std::copy(in, in + n, o);
        } else if constexpr (std::is_floating_point_v<T>) {
          for (std::size_t i = 0; i < n; ++i) o[i] = static_cast<T>(in[i]);
        } else {
          const double lo = double(std::numeric_limits<T>::lowest());
          const double hi = double(std::numeric_limits<T>::max());
          for (std::size_t i = 0; i < n; ++i) {
            double v = double(in[i]);
            if constexpr (std::is_floating_point_v<S>) {
              v = std::isnan(v) ? 0.0 : std::nearbyint(v);
            }
            o[i] = static_cast<T>(std::clamp(v, lo, hi));
          }
        }
        return out;
      },
      any);
}

std::array<double, 2> value_range(const AnyGrid& any) {
  return std::visit(
      [](const auto& g) -> std::array<double, 2> {
        using T = typename std::decay_t<decltype(g)>::value_type;
        if (g.size() == 0) return {0.0, 0.0};
        if constexpr (std::is_floating_point_v<T>) {  // finite values only
          double mn = std::numeric_limits<double>::infinity(), mx = -mn;
          for (T v : g.values())
            if (std::isfinite(v)) mn = std::min(mn, double(v)), mx = std::max(mx, double(v));
          if (mn > mx) return {0.0, 0.0};
          return {mn, mx};
        } else {
          const auto [mn, mx] = std::minmax_element(g.values().begin(), g.values().end());
          return {double(*mn), double(*mx)};
        }
      },
      any);
}

#define VOXRIG_INSTANTIATE(T) template Grid<T> convert<T>(const AnyGrid&);
VOXRIG_INSTANTIATE(std::uint8_t)
VOXRIG_INSTANTIATE(std::int8_t)
VOXRIG_INSTANTIATE(std::uint16_t)
VOXRIG_INSTANTIATE(std::int16_t)
VOXRIG_INSTANTIATE(std::uint32_t)
VOXRIG_INSTANTIATE(std::int32_t)
VOXRIG_INSTANTIATE(float)
VOXRIG_INSTANTIATE(double)
#undef VOXRIG_INSTANTIATE

}  // namespace voxrig
