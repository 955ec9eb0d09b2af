#pragma once
// Slices read through an ITK ImageIO and stacked into one grid: what the DICOM and TIFF readers
// share (private to src/io).
#include <itkImageIOBase.h>

#include <array>
#include <cstddef>
#include <string>
#include <variant>
#include <vector>

#include "voxrig/core/grid.hpp"

namespace voxrig::detail {

struct SliceInfo {
  std::string file;
  Index3 dims{1, 1, 1};
  std::array<double, 3> spacing{1, 1, 1}, origin{0, 0, 0};
  std::array<double, 9> direction{1, 0, 0, 0, 1, 0, 0, 0, 1};
  VoxelType type = VoxelType::u8;
  double along = 0;  // position along the slice normal, mm
};


// Information of one 2-D (or 3-D) file through an ITK ImageIO.
SliceInfo slice_info(itk::ImageIOBase* io, const std::string& file);
// Reads the whole of slice `s` into dst.
void read_pixels(itk::ImageIOBase* io, const SliceInfo& s, void* dst);
// A length in mm for messages (6 significant digits).
std::string fmt_mm(double v);

// Stacks equal-sized 2-D slices (already sorted) into one grid.
template <class Reader>
AnyGrid stack(const std::vector<SliceInfo>& slices, const Geometry& g, const Reader& read_one) {
  AnyGrid out = make_grid(slices.front().type, g);
  const std::size_t bytes = std::size_t(g.dims[0]) * std::size_t(g.dims[1]) * voxel_size(slices.front().type);
  char* base = std::visit([](auto& x) { return reinterpret_cast<char*>(x.data()); }, out);
  for (std::size_t k = 0; k < slices.size(); ++k) read_one(slices[k], base + k * bytes);
  return out;
}

}  // namespace voxrig::detail
