#include "slice_stack.hpp"

#include <algorithm>
#include <sstream>

#include "itk_util.hpp"
#include "voxrig/core/error.hpp"

namespace voxrig::detail {

SliceInfo slice_info(itk::ImageIOBase* io, const std::string& file) {
  SliceInfo s;
  s.file = file;
  const QuietStderr quiet;
  try {
    if (!io->CanReadFile(file.c_str())) throw InvalidData("'" + file + "': not a readable image");
    io->SetFileName(file);
    io->ReadImageInformation();
  } catch (const itk::ExceptionObject& e) {
    throw InvalidData("'" + file + "': unreadable header: " + itk_one_line(e.GetDescription()));
  }
  const unsigned nd = io->GetNumberOfDimensions();
  if (io->GetNumberOfComponents() != 1)
    throw InvalidData("'" + file + "': has " + std::to_string(io->GetNumberOfComponents()) +
                      " components per voxel (RGB?); only scalar volumes are supported");
  for (unsigned a = 3; a < nd; ++a)
    if (io->GetDimensions(a) != 1)
      throw InvalidData("'" + file + "': has " + std::to_string(nd) + " dimensions; only 3-D scalar volumes are supported");
  s.type = itk_voxel_type(io->GetComponentType(), io->GetComponentSize(), file);
  for (unsigned a = 0; a < std::min(nd, 3u); ++a) {
    const auto n = io->GetDimensions(a);
    if (n == 0 || n > 1000000) throw InvalidData("'" + file + "': bad dimension " + std::to_string(n));
    s.dims[a] = int(n);
    s.spacing[a] = io->GetSpacing(a);
    s.origin[a] = io->GetOrigin(a);
    const auto dir = io->GetDirection(a);
    for (unsigned r = 0; r < 3; ++r) s.direction[3 * r + a] = r < dir.size() ? dir[r] : (r == a);
  }
  if (nd == 2) {  // the slice normal completes the frame
    const Vec3 u(s.direction[0], s.direction[3], s.direction[6]), v(s.direction[1], s.direction[4], s.direction[7]);
    const Vec3 w = u.cross(v);
    s.direction[2] = w.x(), s.direction[5] = w.y(), s.direction[8] = w.z();
  }
  return s;
}

void read_pixels(itk::ImageIOBase* io, const SliceInfo& s, void* dst) { itk_read_all(io, dst, s.file, "pixel data unreadable"); }

std::string fmt_mm(double v) {
  std::ostringstream os;
  os.precision(6);
  os << v;
  return os.str();
}

}  // namespace voxrig::detail
