#pragma once
// Backends loaded on first use.
//
// The libraries behind some file formats take long to load: OpenVDB about 50 ms, GDCM's DICOM
// dictionaries about 30 ms, ITK about 10 ms, cpp-httplib with OpenSSL about 4 ms, paid at every
// process start when linked (a script
// that runs voxrig per file or per label pays it each time). So voxrig's libraries do not link
// them. Each lives in a backend library beside libvoxrig_core.so, loaded with dlopen the first
// time a file needs it:
//   libvoxrig_itk_nrrd.so, libvoxrig_itk_meta.so, libvoxrig_itk_nifti.so
//                         NRRD, MetaImage and NIfTI, each through its ITK reader and writer
//   libvoxrig_series.so   DICOM (ITK's GDCM reader) and TIFF (ITK's libtiff reader)
//   libvoxrig_openvdb.so  OpenVDB files
//   libvoxrig_mesh.so     the editor's surface meshes (OpenVDB's volume-to-mesh)
//   libvoxrig_server.so   the editor's HTTP server (cpp-httplib, which loads OpenSSL)
// A backend hands back a table of functions (plain C++ function pointers: the same compiler and
// standard library build every part); the public functions of io/ and edit/ forward to it. So
// `voxrig --version` loads none of them, and `voxrig info` of a NRRD file loads ITK's NRRD reader
// only.
//
// Loading is once per process and thread-safe; a backend is never unloaded. The DICOM reader's
// child process (io/isolate) is forked after its backend is loaded, so the child never calls the
// loader.
#include <string>
#include <vector>

namespace voxrig {

/// The table `voxrig_<entry>()` of the backend library `libvoxrig_<library>.so`, which lies in
/// the folder of libvoxrig_core.so; the library is loaded the first time. Throws IoError naming
/// the library and the loader's reason when it is missing, cannot be loaded or lacks the entry.
const void* backend_table(const std::string& library, const std::string& entry);

template <class Table>
const Table& backend_functions(const std::string& library, const std::string& entry) {
  return *static_cast<const Table*>(backend_table(library, entry));
}

/// The backend libraries this process has loaded so far ("itk_nrrd", "openvdb", ...), in load order.
std::vector<std::string> loaded_backends();

}  // namespace voxrig
