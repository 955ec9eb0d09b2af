// NRRD, MetaImage and NIfTI: forwarded to the ITK backend of the format (backend_itk.cpp,
// libvoxrig_itk_nrrd.so, _meta or _nifti),
// loaded the first time such a file is read or written.
#include "voxrig/io/itk_io.hpp"

#include "backends.hpp"

namespace voxrig {

AnyGrid read_itk(const std::filesystem::path& path, VolumeFormat f) { return detail::itk_backend(f).read(path, f); }

void write_itk(const std::filesystem::path& staged, const AnyGrid& v, VolumeFormat f, bool compress) {
  detail::itk_backend(f).write(staged, v, f, compress);
}

}  // namespace voxrig
