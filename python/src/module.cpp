// voxrig._voxrig: the Python module's native part, over the same library as the CLI.
//
// Arrays are indexed [z, y, x] (x fastest), as voxrig's grids are stored; geometry is given x
// first (spacing (sx, sy, sz) in mm, as in file headers and the CLI). Arrays come in without a
// copy (a C-contiguous array of a supported dtype is borrowed for the call) and results go out
// without one (the array owns the C++ buffer through a capsule). Every heavy call releases the GIL;
// Ctrl-C stops the running step through voxrig's stop request and raises KeyboardInterrupt (see
// interruptible()). voxrig's errors become Python exceptions:
// InvalidArgument and InvalidData are ValueErrors, IoError an OSError, OverBudget a MemoryError.
// The Python layer (python/voxrig/__init__.py) adds the keyword interface and the docstrings.
//
// The bindings are laid out as src/ is: one file per library area (python/src/<area>.cpp), over
// the helpers in bindings.hpp.
#include "bindings.hpp"

using namespace voxrig::bindings;

PYBIND11_MODULE(_voxrig, m) {
  m.doc() = "voxrig's native module (use the voxrig package, which documents every call)";
  register_errors(m);
  PYBIND11_NUMPY_DTYPE(NodeRow, voxel, position, world, dt, radius_mm, parent, cmb);

  m.def("set_memory_budget", [](std::uint64_t bytes) { voxrig::set_memory_budget(bytes); });
  m.def("memory_budget", [] { return voxrig::memory_budget(); });

  bind_volume(m);
  bind_volume_files(m);
  bind_codec(m);
  bind_distance(m);
  bind_skeleton(m);
  bind_labels(m);
  bind_rig(m);
  bind_tree(m);
  bind_blocks(m);
  bind_clips(m);
  bind_render(m);
}
