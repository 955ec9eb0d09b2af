#pragma once
// Dense 3-D grids typed by voxel type, with their physical geometry (method §0).
//
// Layout: nx*ny*nz samples, x fastest: index = i + nx*(j + ny*k).
// Geometry: world = origin + direction * (spacing ⊙ ijk); origin is the centre of voxel (0,0,0),
// spacing in mm, direction a 3x3 row-major matrix of direction cosines (columns are the axes).
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <variant>
#include <vector>

#include <Eigen/Core>

#include "voxrig/core/allocator.hpp"

namespace voxrig {

using Index3 = std::array<int, 3>;
using Vec3 = Eigen::Vector3d;

struct Geometry {
  Index3 dims{0, 0, 0};                                    // voxels along x, y, z
  std::array<double, 3> spacing{1.0, 1.0, 1.0};            // mm, > 0
  std::array<double, 3> origin{0.0, 0.0, 0.0};             // mm, centre of voxel (0,0,0)
  std::array<double, 9> direction{1, 0, 0, 0, 1, 0, 0, 0, 1};  // row-major 3x3

  std::size_t voxel_count() const {
    return std::size_t(dims[0]) * std::size_t(dims[1]) * std::size_t(dims[2]);
  }
  bool isotropic() const { return spacing[0] == spacing[1] && spacing[1] == spacing[2]; }
  /// Index space (real-valued ijk) to world (mm).
  Vec3 index_to_world(const Vec3& ijk) const;
  /// World (mm) to real-valued index space.
  Vec3 world_to_index(const Vec3& xyz) const;
  /// 4x4 affine matrix from index space to world, as used by OpenVDB and glTF.
  Eigen::Matrix4d index_to_world_matrix() const;
  /// Throws InvalidData unless dims > 0, spacing > 0 and finite, direction invertible.
  void validate() const;
  bool operator==(const Geometry&) const = default;
};

/// The voxel types voxrig reads, writes and processes.
enum class VoxelType { u8, i8, u16, i16, u32, i32, f32, f64 };

std::string_view to_string(VoxelType t);
/// Parses "uint8", "int16", "float32", "float", "double", ... Throws InvalidArgument.
VoxelType parse_voxel_type(std::string_view name);
std::size_t voxel_size(VoxelType t);

template <class T>
struct VoxelTypeOf;
template <> struct VoxelTypeOf<std::uint8_t> { static constexpr VoxelType value = VoxelType::u8; };
template <> struct VoxelTypeOf<std::int8_t> { static constexpr VoxelType value = VoxelType::i8; };
template <> struct VoxelTypeOf<std::uint16_t> { static constexpr VoxelType value = VoxelType::u16; };
template <> struct VoxelTypeOf<std::int16_t> { static constexpr VoxelType value = VoxelType::i16; };
template <> struct VoxelTypeOf<std::uint32_t> { static constexpr VoxelType value = VoxelType::u32; };
template <> struct VoxelTypeOf<std::int32_t> { static constexpr VoxelType value = VoxelType::i32; };
template <> struct VoxelTypeOf<float> { static constexpr VoxelType value = VoxelType::f32; };
template <> struct VoxelTypeOf<double> { static constexpr VoxelType value = VoxelType::f64; };

/// A dense grid of T with its geometry.
template <class T>
class Grid {
 public:
  using value_type = T;
  static constexpr VoxelType type = VoxelTypeOf<T>::value;

  struct Uninitialized {};

  Grid() = default;
  explicit Grid(const Geometry& g, T fill = T{}) : geom_(g), data_(g.voxel_count(), fill) {}
  /// Storage left uninitialised: for code that writes every voxel.
  Grid(const Geometry& g, Uninitialized) : geom_(g), data_(g.voxel_count()) {}
  /// A grid over `g.voxel_count()` values that the caller owns (x fastest, then y, then z), kept
  /// alive by `keeper`: nothing is copied. A copy of the grid owns its values.
  static Grid borrow(const Geometry& g, T* values, std::shared_ptr<const void> keeper) {
    Grid out;
    out.geom_ = g;
    out.data_ = VoxelVector<T>::borrow(values, g.voxel_count(), std::move(keeper));
    return out;
  }

  const Geometry& geometry() const { return geom_; }
  Geometry& geometry() { return geom_; }
  const Index3& dims() const { return geom_.dims; }
  int nx() const { return geom_.dims[0]; }
  int ny() const { return geom_.dims[1]; }
  int nz() const { return geom_.dims[2]; }
  std::size_t size() const { return data_.size(); }

  std::size_t index(int i, int j, int k) const {
    return std::size_t(i) + std::size_t(nx()) * (std::size_t(j) + std::size_t(ny()) * std::size_t(k));
  }
  bool contains(int i, int j, int k) const {
    return i >= 0 && j >= 0 && k >= 0 && i < nx() && j < ny() && k < nz();
  }
  T& operator()(int i, int j, int k) { return data_[index(i, j, k)]; }
  const T& operator()(int i, int j, int k) const { return data_[index(i, j, k)]; }
  /// Value at (i,j,k), or `outside` for positions outside the grid.
  T at_or(int i, int j, int k, T outside = T{}) const {
    return contains(i, j, k) ? (*this)(i, j, k) : outside;
  }

  T* data() { return data_.data(); }
  const T* data() const { return data_.data(); }
  VoxelVector<T>& values() { return data_; }
  const VoxelVector<T>& values() const { return data_; }

 private:
  Geometry geom_;
  VoxelVector<T> data_;
};

/// A binary object: 1 = object, 0 = background.
using Mask = Grid<std::uint8_t>;
/// A <3,4,5> distance field in chamfer units (max value < 65536 for any grid that fits memory).
using DistanceField = Grid<std::uint16_t>;

/// A grid of any supported voxel type, as files deliver them.
using AnyGrid = std::variant<Grid<std::uint8_t>, Grid<std::int8_t>, Grid<std::uint16_t>,
                             Grid<std::int16_t>, Grid<std::uint32_t>, Grid<std::int32_t>,
                             Grid<float>, Grid<double>>;

const Geometry& geometry_of(const AnyGrid& g);
VoxelType type_of(const AnyGrid& g);
/// An empty (zero-filled) grid of the given type and geometry; `zero` false leaves the storage
/// uninitialised, for a writer of every voxel.
AnyGrid make_grid(VoxelType t, const Geometry& g, bool zero = true);

/// Converts any grid to another voxel type with a saturating, rounding cast.
template <class T>
Grid<T> convert(const AnyGrid& g);

/// Minimum and maximum of the finite values, as double. Empty (or all non-finite) grids give {0, 0}.
std::array<double, 2> value_range(const AnyGrid& g);

}  // namespace voxrig
