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
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <cstring>
#include <exception>
#include <optional>
#include <type_traits>

#include <signal.h>

#include <nlohmann/json.hpp>

#include "voxrig/io/vdb_io.hpp"
#include "voxrig/core/block_halo.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/core/grid.hpp"
#include "voxrig/core/memory.hpp"
#include "voxrig/core/progress.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/dt/chamfer345.hpp"
#include "voxrig/dt/euclidean.hpp"
#include "voxrig/dt/metric.hpp"
#include "voxrig/path/centerline_formats.hpp"
#include "voxrig/io/volume_io.hpp"
#include "voxrig/interchange/bvh.hpp"
#include "voxrig/interchange/retarget.hpp"
#include "voxrig/pipeline/animate.hpp"
#include "voxrig/rig/rig.hpp"
#include "voxrig/codec/vxs.hpp"
#include "voxrig/pipeline/labels.hpp"
#include "voxrig/pipeline/skeletonize.hpp"
#include "voxrig/render/image.hpp"
#include "voxrig/pose/animation.hpp"
#include "voxrig/pose/armature.hpp"
#include "voxrig/pose/pose.hpp"
#include "voxrig/regrow/grey.hpp"
#include "voxrig/regrow/reconstruct.hpp"
#include "voxrig/render/render.hpp"
#include "voxrig/tree/skeleton_tree.hpp"
#include "voxrig/tree/tree_io.hpp"

namespace py = pybind11;
using namespace voxrig;

namespace {

// ---- errors ------------------------------------------------------------------------------------

PyObject* g_error = nullptr;
PyObject* g_invalid_argument = nullptr;
PyObject* g_invalid_data = nullptr;
PyObject* g_io_error = nullptr;
PyObject* g_over_budget = nullptr;

PyObject* new_exception(py::module_& m, const char* name, PyObject* bases, const char* doc) {
  const std::string full = std::string("voxrig.") + name;
  PyObject* e = PyErr_NewExceptionWithDoc(full.c_str(), doc, bases, nullptr);
  if (!e) throw py::error_already_set();
  m.add_object(name, py::handle(e));
  return e;
}

void register_errors(py::module_& m) {
  g_error = new_exception(m, "Error", PyExc_Exception, "Base of every voxrig error.");
  g_invalid_argument = new_exception(m, "InvalidArgument", py::make_tuple(py::handle(g_error), py::handle(PyExc_ValueError)).release().ptr(),
                                     "A parameter outside its range, or options that contradict each other.");
  g_invalid_data = new_exception(m, "InvalidData", py::make_tuple(py::handle(g_error), py::handle(PyExc_ValueError)).release().ptr(),
                                 "Input data that cannot be processed: a malformed file, an empty object.");
  g_io_error = new_exception(m, "IoError", py::make_tuple(py::handle(g_error), py::handle(PyExc_OSError)).release().ptr(),
                             "A file that cannot be opened, read or written.");
  g_over_budget = new_exception(m, "OverBudget",
                                py::make_tuple(py::handle(g_invalid_data), py::handle(PyExc_MemoryError)).release().ptr(),
                                "An allocation the memory budget refuses (voxrig.set_memory_budget).");
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const Cancelled&) {
      PyErr_SetString(PyExc_KeyboardInterrupt, "cancelled");
    } catch (const OverBudget& e) {
      PyErr_SetString(g_over_budget, e.what());
    } catch (const InvalidArgument& e) {
      PyErr_SetString(g_invalid_argument, e.what());
    } catch (const InvalidData& e) {
      PyErr_SetString(g_invalid_data, e.what());
    } catch (const IoError& e) {
      PyErr_SetString(g_io_error, e.what());
    } catch (const Error& e) {
      PyErr_SetString(g_error, e.what());
    }
  });
}

// ---- calls without the GIL, with Ctrl-C ---------------------------------------------------------

// Ctrl-C during a call. Python's own SIGINT handler only marks the signal for the main thread's
// next bytecode, which a call into voxrig does not reach until it returns; so while a call runs
// on the main thread, SIGINT also goes to a handler of ours that asks every running voxrig step
// to stop (request_stop(), async-signal-safe) and then hands the signal on to Python's handler.
// The step unwinds with voxrig::Cancelled, and the call raises Python's KeyboardInterrupt.
struct sigaction g_python_sigint {};

extern "C" void on_sigint_during_call(int sig) {
  request_stop();
  if (g_python_sigint.sa_handler != SIG_DFL && g_python_sigint.sa_handler != SIG_IGN) g_python_sigint.sa_handler(sig);
}

bool on_main_thread() {
  static const unsigned long main_id = py::module_::import("threading").attr("main_thread")().attr("ident").cast<unsigned long>();
  return PyThread_get_thread_ident() == main_id;
}

// Runs f(progress) with the GIL released (other Python threads run meanwhile; two threads may call
// voxrig at once) on the calling thread, with Ctrl-C as above on the main thread.
template <class F>
auto interruptible(F&& f) {
  Progress& hook = null_progress();  // every Progress reports a stop request
  bool watching = false;
  if (on_main_thread()) {
    struct sigaction current {};
    ::sigaction(SIGINT, nullptr, &current);
    // Only over Python's handler: SIGINT ignored, or left to the system, stays so.
    if (current.sa_handler != SIG_DFL && current.sa_handler != SIG_IGN && current.sa_handler != on_sigint_during_call) {
      g_python_sigint = current;
      struct sigaction mine = current;
      mine.sa_handler = on_sigint_during_call;
      ::sigaction(SIGINT, &mine, nullptr);
      watching = true;
    }
  }
  struct Restore {
    bool on;
    ~Restore() {
      if (on) ::sigaction(SIGINT, &g_python_sigint, nullptr);
    }
  } restore{watching};
  using R = decltype(f(hook));
  std::optional<R> result;
  try {
    py::gil_scoped_release nogil;
    result.emplace(f(hook));
  } catch (const Cancelled&) {
    if (watching && stop_requested()) {
      clear_stop_request();
      if (PyErr_CheckSignals() != 0) throw py::error_already_set();  // KeyboardInterrupt (or the user's handler's)
    }
    throw;
  }
  // A stop that came after the step's last check: the result stands, and Python raises its
  // KeyboardInterrupt at the next bytecode.
  if (watching && stop_requested()) clear_stop_request();
  return std::move(*result);
}

// ---- geometry ----------------------------------------------------------------------------------

std::array<double, 3> triple(const py::handle& h, const char* what) {
  const auto v = h.cast<std::vector<double>>();
  if (v.size() != 3) throw InvalidArgument(std::string(what) + " must have 3 values (x, y, z), not " + std::to_string(v.size()));
  return {v[0], v[1], v[2]};
}

Geometry geometry_for(const Index3& dims, const py::object& spacing, const py::object& origin, const py::object& direction) {
  Geometry g;
  g.dims = dims;
  if (!spacing.is_none()) {
    g.spacing = triple(spacing, "spacing");
    for (double s : g.spacing)
      if (!(s > 0) || !std::isfinite(s)) throw InvalidArgument("spacing must be positive and finite (mm), not " + std::to_string(s));
  }
  if (!origin.is_none()) g.origin = triple(origin, "origin");
  if (!direction.is_none()) {
    std::vector<double> d;
    py::array_t<double, py::array::c_style | py::array::forcecast> a(direction);
    d.assign(a.data(), a.data() + a.size());
    if (d.size() != 9) throw InvalidArgument("direction must be a 3x3 matrix (9 values), not " + std::to_string(d.size()) + " values");
    std::copy(d.begin(), d.end(), g.direction.begin());
  }
  g.validate();
  return g;
}

// ---- arrays in: borrowed ------------------------------------------------------------------------

template <class T>
AnyGrid borrow_as(const py::array& a, const Geometry& g) {
  auto keeper = std::make_shared<py::object>(a);  // holds the array; released with the GIL held
  std::shared_ptr<const void> hold(keeper.get(), [keeper](const void*) mutable {
    py::gil_scoped_acquire gil;
    keeper.reset();
  });
  return Grid<T>::borrow(g, static_cast<T*>(const_cast<void*>(a.data())), std::move(hold));
}

Index3 dims_of(const py::array& a) {
  if (a.ndim() != 3)
    throw InvalidArgument("expected a 3-D array indexed [z, y, x], not a " + std::to_string(a.ndim()) + "-D one");
  if (!(a.flags() & py::array::c_style))
    throw InvalidArgument("the array is not C-contiguous (a view or a transpose?); pass numpy.ascontiguousarray(a)");
  for (int i = 0; i < 3; ++i)
    if (a.shape(i) <= 0 || a.shape(i) > (py::ssize_t(1) << 31) - 1)
      throw InvalidArgument("the array's shape must be positive on every axis");
  return {int(a.shape(2)), int(a.shape(1)), int(a.shape(0))};
}

// The array as a grid of its own dtype, without a copy. TypeError for a dtype voxrig has no grid for.
AnyGrid grid_of(const py::array& a, const Geometry& g) {
  const char k = a.dtype().kind();
  const auto n = a.itemsize();
  // '=' native, '|' not applicable (one byte), '<' or '>' explicit: only little endian is native here.
  const char order = a.dtype().byteorder();
  if (n > 1 && order == '>')
    throw py::type_error("the array is big-endian (dtype " + std::string(py::str(a.dtype())) +
                         "); pass a.astype(a.dtype.newbyteorder('='))");
  if (k == 'b') return borrow_as<std::uint8_t>(a, g);  // numpy bools are bytes of 0 and 1
  if (k == 'u' && n == 1) return borrow_as<std::uint8_t>(a, g);
  if (k == 'i' && n == 1) return borrow_as<std::int8_t>(a, g);
  if (k == 'u' && n == 2) return borrow_as<std::uint16_t>(a, g);
  if (k == 'i' && n == 2) return borrow_as<std::int16_t>(a, g);
  if (k == 'u' && n == 4) return borrow_as<std::uint32_t>(a, g);
  if (k == 'i' && n == 4) return borrow_as<std::int32_t>(a, g);
  if (k == 'f' && n == 4) return borrow_as<float>(a, g);
  if (k == 'f' && n == 8) return borrow_as<double>(a, g);
  throw py::type_error("unsupported dtype " + std::string(py::str(a.dtype())) +
                       ": voxrig's volumes hold bool, (u)int8, (u)int16, (u)int32, float32 or float64 voxels");
}

const void* data_of(const AnyGrid& g) {
  return std::visit([](const auto& x) -> const void* { return x.data(); }, g);
}

// ---- arrays out: owning the C++ buffer ----------------------------------------------------------

template <class T>
py::array array_owning(Grid<T>&& grid) {
  auto* held = new Grid<T>(std::move(grid));
  py::capsule owner(held, [](void* p) { delete static_cast<Grid<T>*>(p); });
  const Index3 d = held->dims();
  return py::array_t<T>({py::ssize_t(d[2]), py::ssize_t(d[1]), py::ssize_t(d[0])}, held->data(), owner);
}

py::array array_owning(AnyGrid&& g) {
  return std::visit([](auto&& x) { return array_owning(std::move(x)); }, std::move(g));
}

// ---- the Volume: a grid and its geometry ----------------------------------------------------------

struct Volume {
  AnyGrid grid;
  py::object array;  // the numpy array over grid's buffer (borrowed in, or owning out)
};

Volume volume_from_array(const py::array& a, const py::object& spacing, const py::object& origin, const py::object& direction) {
  const Geometry g = geometry_for(dims_of(a), spacing, origin, direction);
  return Volume{grid_of(a, g), a};
}

Volume volume_owning(AnyGrid&& g) {
  Volume v;
  v.grid = std::move(g);
  // Volume.array views this grid, with the Python Volume object as the array's base.
  return v;
}

py::array view_of(Volume& v, py::handle owner) {
  return std::visit(
      [&](auto& x) -> py::array {
        using T = typename std::decay_t<decltype(x)>::value_type;
        const Index3 d = x.dims();
        return py::array_t<T>({py::ssize_t(d[2]), py::ssize_t(d[1]), py::ssize_t(d[0])}, x.data(), owner);
      },
      v.grid);
}

py::tuple tuple3(const std::array<double, 3>& a) { return py::make_tuple(a[0], a[1], a[2]); }

// ---- segmentation for the mask-taking calls ----------------------------------------------------------

SegmentRule rule_for(const py::object& threshold, const py::object& label) {
  SourceRequest req;
  if (!threshold.is_none()) req.threshold = threshold.cast<double>();
  if (!label.is_none()) req.label = label.cast<double>();
  return source_for(req).rule;
}

// A volume made from a numpy bool array (its bytes are 0 and 1: a mask as it is).
bool is_bool_volume(const Volume& v) { return v.array && py::array(v.array).dtype().kind() == 'b'; }

// Whether every byte is 0 or 1 (a uint8 array that is already a mask), 64 at a time.
bool zero_one(const std::uint8_t* d, std::size_t n) {
  std::size_t i = 0;
  for (; i + 64 <= n; i += 64) {
    std::uint8_t high = 0;
    for (std::size_t j = 0; j < 64; ++j) high |= d[i + j];
    if (high > 1) return false;
  }
  for (; i < n; ++i)
    if (d[i] > 1) return false;
  return true;
}

// A mask of the array: the array itself, without a copy, when it is bool or 0/1 uint8 and the
// rule is the default (the mask segment() would make equals it).
Mask mask_of(const AnyGrid& g, const SegmentRule& rule, bool is_bool) {
  if (rule.mode == SegmentRule::Mode::positive) {
    const auto* m = std::get_if<Mask>(&g);
    if (m && (is_bool || zero_one(m->data(), m->size())))
      return Mask::borrow(m->geometry(), const_cast<std::uint8_t*>(m->data()), std::shared_ptr<const void>(m, [](const void*) {}));
  }
  return segment(g, rule);
}

// ---- the tree ----------------------------------------------------------------------------------

struct NodeRow {
  std::int32_t voxel[3];
  double position[3];
  double world[3];
  double dt;
  double radius_mm;
  std::int32_t parent;
  bool cmb;
};

struct Tree {
  std::shared_ptr<const SkeletonTree> t;
};

py::array nodes_of(const SkeletonTree& t) {
  auto* rows = new std::vector<NodeRow>(t.nodes.size());
  const double unit = t.metric.unit_mm(t.grid);
  for (std::size_t i = 0; i < t.nodes.size(); ++i) {
    const TreeNode& n = t.nodes[i];
    NodeRow& r = (*rows)[i];
    const Vec3 w = t.grid.index_to_world(n.position);
    for (int a = 0; a < 3; ++a) r.voxel[a] = n.voxel[std::size_t(a)], r.position[a] = n.position[a], r.world[a] = w[a];
    r.dt = n.dt, r.radius_mm = n.dt * unit, r.parent = n.parent, r.cmb = n.cmb;
  }
  py::capsule owner(rows, [](void* p) { delete static_cast<std::vector<NodeRow>*>(p); });
  return py::array_t<NodeRow>({py::ssize_t(rows->size())}, rows->data(), owner);
}

py::object json_to_py(const nlohmann::json& j) { return py::module_::import("json").attr("loads")(j.dump()); }
nlohmann::json py_to_json(const py::handle& o) {
  return nlohmann::json::parse(py::module_::import("json").attr("dumps")(o).cast<std::string>());
}

Tree make_tree(SkeletonTree&& t) { return Tree{std::make_shared<const SkeletonTree>(std::move(t))}; }

// ---- rendering ---------------------------------------------------------------------------------

py::array rgba_owning(const Image& img) {
  auto* px = new std::vector<std::uint8_t>(std::size_t(img.width) * std::size_t(img.height) * 4);
  for (std::size_t i = 0, n = std::size_t(img.width) * std::size_t(img.height); i < n; ++i) {
    std::memcpy(px->data() + 4 * i, img.rgb.data() + 3 * i, 3);
    (*px)[4 * i + 3] = 255;
  }
  py::capsule owner(px, [](void* p) { delete static_cast<std::vector<std::uint8_t>*>(p); });
  return py::array_t<std::uint8_t>({py::ssize_t(img.height), py::ssize_t(img.width), py::ssize_t(4)}, px->data(), owner);
}

RenderMode render_mode(const std::string& s) {
  if (s == "shaded") return RenderMode::shaded;
  if (s == "mip") return RenderMode::mip;
  if (s == "dvr") return RenderMode::dvr;
  throw InvalidArgument("mode must be 'shaded', 'mip' or 'dvr', not '" + s + "'");
}

MetricKind metric_kind(const std::string& s) { return parse_metric_kind(s); }

// ---- blocks of chunked volumes (voxrig.dask) ---------------------------------------------------------

// A C-contiguous 3-D array of T as a block: its dims (x, y, z) and data. Blocks come from
// voxrig.dask, which hands over arrays of the right dtype; anything else is a programming error.
template <class T>
std::pair<Index3, const T*> block_of(const py::array& a) {
  if (!py::isinstance<py::array_t<T>>(a) || a.ndim() != 3 || !(a.flags() & py::array::c_style))
    throw py::type_error("voxrig block: expected a C-contiguous 3-D array of " + std::string(py::str(py::dtype::of<T>())));
  return {{int(a.shape(2)), int(a.shape(1)), int(a.shape(0))}, static_cast<const T*>(a.data())};
}

template <class T>
py::array_t<T> new_block(const Index3& d) {
  return py::array_t<T>({py::ssize_t(d[2]), py::ssize_t(d[1]), py::ssize_t(d[0])});
}


// The 26 neighbours' shells (None past the grid) and their block dims, as voxrig.dask hands them.
template <class T>
struct Halo {
  std::array<const T*, 26> shells{};
  std::array<Index3, 26> dims{};
  std::vector<py::array_t<T>> keep;  // the arrays the pointers point into
};

template <class T>
Halo<T> halo_of(const Index3& d, const py::sequence& neighbour_dims, const py::sequence& shells) {
  if (py::len(shells) != 26 || py::len(neighbour_dims) != 26)
    throw py::type_error("voxrig block: expected the 26 neighbours' shells and dims");
  Halo<T> h;
  for (int i = 0; i < 26; ++i) {
    const py::object s = shells[std::size_t(i)], nd = neighbour_dims[std::size_t(i)];
    if (s.is_none()) continue;
    const Index3 n = nd.cast<Index3>();
    const Index3 c = halo_direction(i);
    for (int a = 0; a < 3; ++a)
      if (n[a] < 1 || (c[a] == 0 && n[a] != d[a])) throw py::type_error("voxrig block: a neighbour's dims do not fit the block");
    auto arr = py::array_t<T, py::array::c_style>::ensure(s);
    if (!arr || std::size_t(arr.size()) != block_shell_size(n))
      throw py::type_error("voxrig block: a neighbour's shell has the wrong type or size");
    h.shells[std::size_t(i)] = arr.data();
    h.dims[std::size_t(i)] = n;
    h.keep.push_back(std::move(arr));
  }
  return h;
}

template <class T>
py::array_t<T> shell_of(const Index3& d, const T* values) {
  py::array_t<T> out(py::ssize_t(block_shell_size(d)));
  block_shell(d, values, out.mutable_data());
  return out;
}

ChamferWeights weights_of(const py::object& o) {
  const auto v = o.cast<std::vector<int>>();
  if (v.size() != 7) throw InvalidArgument("chamfer weights: 7 values [x, y, z, xy, xz, yz, xyz]");
  std::array<int, 7> a{};
  std::copy(v.begin(), v.end(), a.begin());
  return ChamferWeights::from_octant_weights(a);
}

struct SkeletalRow {
  std::int32_t voxel[3];
  double dt;
  double score;
  bool cmb;
};

py::tuple skeleton_rows(const Skeleton& s) {
  py::array_t<SkeletalRow> rows(py::ssize_t(s.voxels.size()));
  auto* r = rows.mutable_data();
  for (std::size_t i = 0; i < s.voxels.size(); ++i) {
    const SkeletalVoxel& v = s.voxels[i];
    for (int a = 0; a < 3; ++a) r[i].voxel[a] = v.voxel[std::size_t(a)];
    r[i].dt = v.dt, r[i].score = v.score, r[i].cmb = v.cmb;
  }
  return py::make_tuple(rows, s.object_voxels, s.thinness_voxels, s.cmb_voxels);
}

// The options every skeleton call reads from its keywords.
SkeletonOptions skeleton_options(const py::object& thinness, bool lossless) {
  SkeletonOptions so;
  if (!thinness.is_none()) so.thinness = thinness.cast<double>();
  so.lossless = lossless;
  return so;
}

TreeOptions tree_options(double alpha, const py::object& cull) {
  TreeOptions to;
  to.alpha = alpha;
  if (!cull.is_none()) to.cull_distance = cull.cast<double>();
  to.validate();
  return to;
}

// The metric of a chunked call: the chamfer mask voxrig.dask chose (its 7 weights), or, with no
// weights, the Euclidean metric of grid g.
Metric block_metric(const Geometry& g, const py::object& weights) {
  if (weights.is_none()) return Metric::for_grid(MetricKind::euclidean, g);
  return Metric{.kind = MetricKind::chamfer, .weights = weights_of(weights)};
}

// The camera and picture keywords of the render calls.
RenderOptions render_options(const std::string& mode, int width, int height, double azimuth, double elevation) {
  RenderOptions o;
  o.mode = render_mode(mode);
  o.width = width, o.height = height;
  o.azimuth = azimuth, o.elevation = elevation;
  return o;
}

// An animation a worker evaluates frame by frame: the rig and clip of a file, for one rest tree.
struct FrameClip {
  std::shared_ptr<const SkeletonTree> rest;
  ImportedClip clip;

  /// The options `voxrig animate [--blend]` poses and regrows a frame with.
  static AnimateOptions options(bool blend) {
    AnimateOptions o;
    o.pose.blend = blend;
    return o;
  }
  SkeletonTree tree(int f, bool blend) const {
    return frame_tree(clip.rig, clip.clip, f, options(blend).pose);
  }
  /// Frame f regrown, as `voxrig animate` regrows it (the pipeline's frame path).
  RegrownFrame regrown(int f, bool blend, Progress& p) const {
    return regrow_frame(clip.rig, clip.clip, f, options(blend), false, p);
  }
};

}  // namespace

namespace {

// The Volume class, reading and writing volumes.
void bind_volume(py::module_& m) {
  // Volume -------------------------------------------------------------------------------------
  py::class_<Volume>(m, "Volume", R"doc(A 3-D array and its geometry.

Volume(array, spacing=None, origin=None, direction=None) wraps a C-contiguous 3-D NumPy array
indexed [z, y, x] (x fastest) without copying it: voxrig reads the array where it lies.
spacing=(sx, sy, sz) in mm and origin=(ox, oy, oz) are x first; direction is a 3x3 matrix whose
columns are the x, y and z axes. Defaults: 1 mm, origin 0, identity.

Attributes: array (the voxels, [z, y, x]; for a Volume voxrig made, a view of its own buffer),
shape (nz, ny, nx), spacing, origin (x first), direction (3x3), dtype (voxrig's type name).)doc")
      .def(py::init([](const py::array& a, const py::object& spacing, const py::object& origin, const py::object& direction) {
             return volume_from_array(a, spacing, origin, direction);
           }),
           py::arg("array"), py::arg("spacing") = py::none(), py::arg("origin") = py::none(), py::arg("direction") = py::none())
      .def_property_readonly("array", [](py::object self) {
        Volume& v = self.cast<Volume&>();
        if (v.array) return v.array;
        return py::object(view_of(v, self));
      })
      .def_property_readonly("spacing", [](const Volume& v) { return tuple3(geometry_of(v.grid).spacing); })
      .def_property_readonly("origin", [](const Volume& v) { return tuple3(geometry_of(v.grid).origin); })
      .def_property_readonly("direction", [](const Volume& v) {
        const auto& d = geometry_of(v.grid).direction;
        py::array_t<double> out({3, 3});
        std::copy(d.begin(), d.end(), out.mutable_data());
        return out;
      })
      .def_property_readonly("shape", [](const Volume& v) {
        const Index3 d = geometry_of(v.grid).dims;
        return py::make_tuple(d[2], d[1], d[0]);
      })
      .def_property_readonly("dtype", [](const Volume& v) { return std::string(to_string(type_of(v.grid))); })
      .def("_data_pointer", [](const Volume& v) { return reinterpret_cast<std::uintptr_t>(data_of(v.grid)); })
      // NumPy's array protocol: np.asarray(volume) is volume.array (no copy), np.asarray(volume,
      // dtype) a converted copy; DLPack hands the same buffer to other array libraries.
      .def("__array__", [](py::object self, const py::object& dtype, const py::object& copy) {
        py::object a = self.attr("array");
        if (!dtype.is_none()) return a.attr("astype")(dtype, py::arg("copy") = copy.is_none() ? py::bool_(false) : copy);
        if (!copy.is_none() && copy.cast<bool>()) return a.attr("copy")();
        return a;
      }, py::arg("dtype") = py::none(), py::arg("copy") = py::none())
      .def("__dlpack__", [](py::object self, const py::kwargs& kw) { return self.attr("array").attr("__dlpack__")(**kw); })
      .def("__dlpack_device__", [](py::object self) { return self.attr("array").attr("__dlpack_device__")(); })
      .def("__len__", [](const Volume& v) { return geometry_of(v.grid).dims[2]; })
      .def("__repr__", [](const Volume& v) {
        const Geometry& g = geometry_of(v.grid);
        char b[200];
        std::snprintf(b, sizeof b, "voxrig.Volume(shape=(%d, %d, %d), dtype='%s', spacing=(%g, %g, %g))", g.dims[2], g.dims[1],
                      g.dims[0], std::string(to_string(type_of(v.grid))).c_str(), g.spacing[0], g.spacing[1], g.spacing[2]);
        return std::string(b);
      });

}

// Reading, writing and compressing volumes.
void bind_volume_files(py::module_& m) {
  m.def("read", [](const std::string& path, const std::string& series, const py::object& spacing) {
    SourceRequest req{.path = path, .series = series};
    if (!spacing.is_none()) {
      const auto s = triple(spacing, "spacing");
      req.spacing.assign(s.begin(), s.end());
    }
    const VolumeSource src = source_for(req);  // the same checks as the CLI's and the editor's
    return volume_owning(interruptible([&](Progress&) { return read_source(src); }));
  }, py::arg("path"), py::arg("series") = "", py::arg("spacing") = py::none());

  m.def("write", [](const std::string& path, const Volume& v, bool compress) {
    interruptible([&](Progress&) {
      write_volume(path, v.grid, {.compress = compress});
      return 0;
    });
  }, py::arg("path"), py::arg("volume"), py::arg("compress") = false);

  m.def("compress", [](const Volume& v, bool lossless, const py::object& thinness, const std::string& metric,
                       const py::object& threshold, const py::object& label) {
    CompressOptions co;
    co.lossless = lossless;
    co.skeleton = skeleton_options(thinness, false);
    co.skeleton.metric = metric_kind(metric);
    co.validate();
    const bool is_bool = is_bool_volume(v);
    const bool labels = lossless && threshold.is_none() && label.is_none() && !is_bool && keeps_labels(v.grid);
    const SegmentRule rule = rule_for(threshold, label);
    const Compressed c = interruptible([&](Progress& p) {
      if (labels) return compress_labels(v.grid, co, p);
      return compress(mask_of(v.grid, rule, is_bool), co, p);  // it refuses an empty object
    });
    return py::bytes(reinterpret_cast<const char*>(c.bytes.data()), c.bytes.size());
  }, py::arg("volume"), py::arg("lossless"), py::arg("thinness"), py::arg("metric"), py::arg("threshold"), py::arg("label"));

  m.def("decompress", [](const py::bytes& data) {
    const std::string_view b = data;
    const std::span<const std::uint8_t> bytes(reinterpret_cast<const std::uint8_t*>(b.data()), b.size());
    return volume_owning(interruptible([&](Progress& p) -> AnyGrid {
      Decompressed d = decompress(bytes, p);
      if (d.labels) return std::move(*d.labels);
      return AnyGrid(std::move(d.mask));
    }));
  }, py::arg("data"));

  m.def("write_vdb", [](const std::string& path, const std::vector<std::pair<std::string, const Volume*>>& grids,
                        const Volume* active) {
    std::optional<Mask> on;
    if (active) {
      on = std::visit([](const auto& g) {
        Mask m(g.geometry(), 0);
        const auto* src = g.data();
        auto* dst = m.data();
        for (std::size_t i = 0, n = g.size(); i < n; ++i) dst[i] = src[i] != 0;
        return m;
      }, active->grid);
    }
    std::vector<VdbGrid> out;
    for (const auto& [name, v] : grids) out.push_back({name, &v->grid, on ? &*on : nullptr});
    interruptible([&](Progress&) {
      write_vdb_grids(path, out);
      return 0;
    });
  }, py::arg("path"), py::arg("grids"), py::arg("active"));
}

// Distance transforms, skeletons, trees and rigs of volumes.
void bind_distance_and_skeleton(py::module_& m) {
  // distance -----------------------------------------------------------------------------------
  m.def("distance", [](const Volume& v, const std::string& metric, const py::object& threshold, const py::object& label) {
    const SegmentRule rule = rule_for(threshold, label);
    const bool is_bool = is_bool_volume(v);
    return array_owning(interruptible([&](Progress& p) -> AnyGrid {
      const Mask mask = mask_of(v.grid, rule, is_bool);
      const Metric mt = Metric::for_grid(metric_kind(metric), mask.geometry());
      if (mt.kind == MetricKind::euclidean) return euclidean_distance(mask, p);
      return chamfer_field(mask, mt.weights, {}, p).to_grid();
    }));
  }, py::arg("volume"), py::arg("metric"), py::arg("threshold"), py::arg("label"));

  // skeleton -----------------------------------------------------------------------------------
  m.def("skeleton", [](const Volume& v, const py::object& thinness, double alpha, bool lossless, const std::string& metric,
                       const py::object& cull, const py::object& threshold, const py::object& label) {
    const bool is_bool = is_bool_volume(v);
    SkeletonOptions so = skeleton_options(thinness, lossless);
    so.metric = metric_kind(metric);
    so.validate();
    const TreeOptions to = tree_options(alpha, cull);
    const SegmentRule rule = rule_for(threshold, label);
    return make_tree(interruptible([&](Progress& p) {
      const Mask mask = mask_of(v.grid, rule, is_bool);
      const Skeleton s = skeleton_from_mask(mask, so, p, nullptr, "the array");
      return build_skeleton_tree(s, to, p);
    }));
  }, py::arg("volume"), py::arg("thinness"), py::arg("alpha"), py::arg("lossless"), py::arg("metric"), py::arg("cull_distance"),
     py::arg("threshold"), py::arg("label"));

  m.def("skeleton_labels", [](const Volume& v, const py::object& thinness, double alpha, bool lossless,
                              const std::string& metric, const py::object& cull, const py::object& labels,
                              std::size_t max_labels, bool rig, double significance, int bones, bool blend,
                              bool centerline, long long dust, double resample) {
    LabelMapOptions lo;
    if (dust < 0) throw InvalidArgument("dust must be a number of voxels >= 0");
    lo.dust = std::uint64_t(dust);
    if (centerline) lo.centerline = CenterlineTreeOptions{.significance = significance, .step = resample};
    lo.skeleton = skeleton_options(thinness, lossless);
    lo.skeleton.metric = metric_kind(metric);
    lo.tree = tree_options(alpha, cull);
    if (!labels.is_none()) lo.labels = LabelSet::parse(py::str(labels).cast<std::string>());
    lo.max_labels = max_labels;
    if (rig) {
      RigOptions ro;
      ro.significance = significance;
      ro.bones = bones;
      ro.blend = blend;
      lo.rig = ro;
    }
    lo.validate();
    auto trees = interruptible([&](Progress& p) { return label_trees(v.grid, lo, p); });
    py::dict out;
    py::dict skipped;
    for (auto& [label, t] : trees) {
      if (t.skipped.empty())
        out[py::int_(label)] = make_tree(std::move(t.tree));
      else
        skipped[py::int_(label)] = t.skipped;
    }
    return py::make_tuple(out, skipped);
  }, py::arg("volume"), py::arg("thinness"), py::arg("alpha"), py::arg("lossless"), py::arg("metric"), py::arg("cull_distance"),
     py::arg("labels"), py::arg("max_labels"), py::arg("rig"), py::arg("significance"), py::arg("bones"), py::arg("blend"),
     py::arg("centerline"), py::arg("dust"), py::arg("resample"));

  m.def("rig", [](const Volume& v, const py::object& thinness, double alpha, bool lossless, const std::string& metric,
                  const py::object& threshold, const py::object& label, double significance, int bones, bool blend,
                  const std::string& templ, const std::string& frame) {
    const bool is_bool = is_bool_volume(v);
    if (frame != "fit" && frame != "lps") throw InvalidArgument("frame must be 'fit' or 'lps', not '" + frame + "'");
    SkeletonOptions so = skeleton_options(thinness, lossless);
    so.metric = metric_kind(metric);
    so.validate();
    const TreeOptions to = tree_options(alpha, py::none());
    RigOptions ro;
    ro.significance = significance;
    ro.bones = bones;
    ro.blend = blend;
    ro.templ = parse_rig_template(templ);
    ro.patient_frame = frame == "lps";
    ro.validate();
    const SegmentRule rule = rule_for(threshold, label);
    return make_tree(interruptible([&](Progress& p) {
      const Mask mask = mask_of(v.grid, rule, is_bool);
      const ResolvedSkeleton rs = so.resolve(mask.geometry());  // the one check, before the DT
      const ObjectField f = field_from_mask(mask, rs, p, nullptr, "the array");
      const SkeletonTree tree = build_skeleton_tree(skeleton_from_field(f, rs, p), to, p);
      const RestObject obj = rest_object(f);
      return build_rig(tree, ro, &obj, p);
    }));
  }, py::arg("volume"), py::arg("thinness"), py::arg("alpha"), py::arg("lossless"), py::arg("metric"), py::arg("threshold"),
     py::arg("label"), py::arg("significance"), py::arg("bones"), py::arg("blend"), py::arg("template") = "auto",
     py::arg("frame") = "fit");
}

// The Tree class and tree files.
void bind_tree(py::module_& m) {
  // Tree ---------------------------------------------------------------------------------------
  py::class_<Tree>(m, "Tree", R"doc(A skeleton tree: the skeletal voxels, joined by the exact minimum spanning tree.

nodes is a structured array, one row per node: voxel (int32 x, y, z: the rest voxel), position
(float64 x, y, z in index space: the posed centre), world (mm), dt (the radius in the metric's
unit), radius_mm, parent (-1 at a root) and cmb (a centre of a maximal ball). Also: root, roots,
metric, dt_unit, unit_mm (mm per unit), thinness, alpha, lossless, object_voxels, total_weight,
shape (nz, ny, nx), spacing, origin (x first).

Methods: joints(tolerance=2.0), the armature's joints as `voxrig joints --json` lists them (a
rig's joints, with their limits, for a rig); rig(significance=1.0, bones=48, blend=True), the rig
of this tree alone (voxrig rig TREE.json: bridges interpolated; voxrig.rig(mask) bridges through
the object); is_rig;
pose(pose, tolerance=2.0, blend=False), a new tree, pose a dict in the pose-file vocabulary;
regrow(ball="chamfer"), the object rebuilt from the balls (a Volume of 0/1 uint8);
regrow_values(rest, forward=False, background=0.0, labels=False), the rest volume's grey values carried onto
this (posed) tree as `voxrig reconstruct --values` carries them (labels=True: a label map, carried
without blending, as --labels), and the object: (values, mask);
to_json(path); to_swc(path); to_networkx().)doc")
      .def_property_readonly("nodes", [](const Tree& t) { return nodes_of(*t.t); })
      .def("__len__", [](const Tree& t) { return t.t->nodes.size(); })
      .def_property_readonly("root", [](const Tree& t) { return t.t->root; })
      .def_property_readonly("roots", [](const Tree& t) { return t.t->roots; })
      .def_property_readonly("metric", [](const Tree& t) { return t.t->metric.name(); })
      .def_property_readonly("dt_unit", [](const Tree& t) { return t.t->metric.dt_unit(); })
      .def_property_readonly("unit_mm", [](const Tree& t) { return t.t->metric.unit_mm(t.t->grid); })
      .def_property_readonly("thinness", [](const Tree& t) { return t.t->thinness; })
      .def_property_readonly("alpha", [](const Tree& t) { return t.t->alpha; })
      .def_property_readonly("lossless", [](const Tree& t) { return t.t->lossless; })
      .def_property_readonly("object_voxels", [](const Tree& t) { return t.t->object_voxels; })
      .def_property_readonly("total_weight", [](const Tree& t) { return t.t->total_weight; })
      .def_property_readonly("is_rig", [](const Tree& t) { return t.t->rig.has_value(); })
      .def("rig", [](const Tree& t, double significance, int bones, bool blend, const std::string& templ) {
        RigOptions ro;
        ro.significance = significance;
        ro.bones = bones;
        ro.blend = blend;
        ro.templ = parse_rig_template(templ);
        return make_tree(interruptible([&](Progress& p) { return build_rig(*t.t, ro, nullptr, p); }));
      }, py::arg("significance") = 1.0, py::arg("bones") = 48, py::arg("blend") = true, py::arg("template") = "auto")
      .def_property_readonly("shape", [](const Tree& t) {
        const Index3 d = t.t->grid.dims;
        return py::make_tuple(d[2], d[1], d[0]);
      })
      .def_property_readonly("spacing", [](const Tree& t) { return tuple3(t.t->grid.spacing); })
      .def_property_readonly("origin", [](const Tree& t) { return tuple3(t.t->grid.origin); })
      .def("joints", [](const Tree& t, double tolerance) {
        ArmatureOptions ao;
        ao.tolerance = tolerance;
        return json_to_py(joints_json(*t.t, build_armature(*t.t, ao)));
      }, py::arg("tolerance") = 2.0)
      .def_property_readonly("template", [](const Tree& t) {
        if (!t.t->rig) return std::string("none");
        return std::string(to_string(interchange::template_of(build_armature(*t.t, {}))));
      })
      .def("bone_names", [](const Tree& t, const std::string& naming, double tolerance) {
        if (naming != "rigify" && naming != "mixamo") throw InvalidArgument("naming must be 'rigify' or 'mixamo', not '" + naming + "'");
        ArmatureOptions ao;
        ao.tolerance = tolerance;
        return interchange::bone_names(build_armature(*t.t, ao), naming == "mixamo" ? BoneNaming::mixamo : BoneNaming::rigify);
      }, py::arg("naming") = "rigify", py::arg("tolerance") = 2.0)
      .def("pose", [](const Tree& t, const py::object& pose, double tolerance, bool blend) {
        const Pose p = parse_pose(py_to_json(pose), "pose");
        PoseOptions po;
        po.tolerance = tolerance;
        po.blend = blend;
        return make_tree(interruptible([&](Progress&) { return apply_pose(*t.t, p, po); }));
      }, py::arg("pose"), py::arg("tolerance") = 2.0, py::arg("blend") = false)
      .def("regrow", [](const Tree& t, const std::string& ball) {
        if (t.t->metric.kind == MetricKind::euclidean && ball == "chamfer")
          throw InvalidArgument("this tree has Euclidean radii (mm): it regrows Euclidean balls only");
        if (ball != "chamfer" && ball != "euclidean") throw InvalidArgument("ball must be 'chamfer' or 'euclidean', not '" + ball + "'");
        const RegrowOptions opt{.shape = ball == "euclidean" ? BallShape::euclidean : BallShape::chamfer345};
        return volume_owning(interruptible([&](Progress& p) { return AnyGrid(reconstruct(*t.t, opt, p)); }));
      }, py::arg("ball") = "chamfer")
      .def("regrow_values", [](const Tree& t, const Volume& rest, bool forward, double background, bool labels) {
        GreyOptions go{.mapping = forward ? ValueMapping::forward : ValueMapping::inverse, .background = background,
                       .labels = labels, .regrow = {}};
        auto [values, object] = interruptible([&](Progress& p) {
          Mask obj;
          AnyGrid v = regrow_values(*t.t, rest.grid, go, p, &obj);
          return std::pair<AnyGrid, Mask>(std::move(v), std::move(obj));
        });
        return py::make_tuple(volume_owning(std::move(values)), volume_owning(AnyGrid(std::move(object))));
      }, py::arg("rest"), py::arg("forward") = false, py::arg("background") = 0.0, py::arg("labels") = false)
      .def("to_json", [](const Tree& t, const std::filesystem::path& path) { write_tree(path, *t.t); }, py::arg("path"))
      .def("to_swc", [](const Tree& t, const std::filesystem::path& path) { write_swc(path, *t.t); }, py::arg("path"))
      .def("_json", [](const Tree& t) { return json_to_py(tree_to_json(*t.t)); })
      .def(py::pickle([](const Tree& t) { return py::bytes(tree_to_json(*t.t).dump()); },
                      [](const py::bytes& b) {
                        return make_tree(tree_from_json(nlohmann::json::parse(std::string(b)), "a pickled voxrig.Tree"));
                      }));

  m.def("read_tree", [](const std::string& path) { return make_tree(interruptible([&](Progress&) { return read_tree(path); })); },
        py::arg("path"));
}

// The block steps voxrig.dask runs on chunked volumes.
void bind_blocks(py::module_& m) {
  // blocks of chunked volumes (voxrig.dask; not public API) ----------------------------------------
  PYBIND11_NUMPY_DTYPE(SkeletalRow, voxel, dt, score, cmb);
  m.def("_edt_codes_xy", [](const py::array& mask, const SquaredSpacing& s2) {
    const auto [d, p] = block_of<std::uint8_t>(mask);
    auto out = new_block<std::uint32_t>(d);
    {
      py::gil_scoped_release nogil;
      edt_codes_xy(d, p, s2, out.mutable_data());
    }
    return out;
  });
  m.def("_edt_z_from_codes", [](const py::sequence& pieces, const SquaredSpacing& s2, bool squared) -> py::array {
    // Whole z columns held by the slabs' pieces, in z order: views (x contiguous) or copies.
    std::vector<py::array_t<std::uint32_t>> keep;
    std::vector<CodeSlab> slabs;
    Index3 d{0, 0, 0};
    for (const auto& item : pieces) {
      if (!py::isinstance<py::array_t<std::uint32_t>>(item)) throw py::type_error("voxrig block: expected uint32 pieces");
      auto arr = py::reinterpret_borrow<py::array_t<std::uint32_t>>(item);
      constexpr py::ssize_t w = sizeof(std::uint32_t);
      if (arr.ndim() != 3 || arr.strides(2) != w || arr.strides(1) % w || arr.strides(0) % w)
        throw py::type_error("voxrig block: expected 3-D uint32 pieces, x contiguous");
      const Index3 n{int(arr.shape(2)), int(arr.shape(1)), int(arr.shape(0))};
      if (slabs.empty()) d = {n[0], n[1], 0};
      if (n[0] != d[0] || n[1] != d[1]) throw py::type_error("voxrig block: the pieces of a column differ in y or x");
      slabs.push_back({arr.data(), n[2], arr.strides(1) / w, arr.strides(0) / w});
      keep.push_back(std::move(arr));
      d[2] += n[2];
    }
    if (slabs.empty()) throw py::type_error("voxrig block: no pieces");
    if (squared) {
      auto out = new_block<double>(d);
      py::gil_scoped_release nogil;
      edt_z_from_codes(d, slabs, s2, out.mutable_data());
      return out;
    }
    auto out = new_block<float>(d);
    py::gil_scoped_release nogil;
    edt_z_from_codes(d, slabs, s2, out.mutable_data());
    return out;
  });
  m.def("_shell", [](const py::array& block) -> py::array {
    if (py::isinstance<py::array_t<double>>(block)) {
      const auto [d, p] = block_of<double>(block);
      return shell_of(d, p);
    }
    const auto [d, p] = block_of<std::uint16_t>(block);
    return shell_of(d, p);
  });
  m.def("_chamfer_start", [](const py::array& mask, const std::array<bool, 6>& at_grid_edge, const py::object& w) {
    const ChamferWeights cw = weights_of(w);
    const auto [d, p] = block_of<std::uint8_t>(mask);
    auto out = new_block<std::uint16_t>(d);
    std::optional<Box3> box;
    {
      py::gil_scoped_release nogil;
      box = chamfer_block_start(d, p, at_grid_edge, cw, out.mutable_data());
    }
    auto shell = shell_of(d, out.data());
    return py::make_tuple(out, shell, box ? py::object(py::make_tuple(box->lo, box->hi)) : py::object(py::none()));
  });
  m.def("_chamfer_round", [](const py::array& values, const py::object& w, const py::sequence& neighbour_dims,
                             const py::sequence& shells) {
    const ChamferWeights cw = weights_of(w);
    const auto [d, p] = block_of<std::uint16_t>(values);
    const Halo<std::uint16_t> h = halo_of<std::uint16_t>(d, neighbour_dims, shells);
    auto out = new_block<std::uint16_t>(d);  // its pages are only touched when the block changes
    bool changed;
    {
      py::gil_scoped_release nogil;
      changed = chamfer_block_relax(d, p, h.shells, h.dims, cw, out.mutable_data());
    }
    if (!changed) return py::make_tuple(values, shell_of(d, p), false);
    auto before = shell_of(d, p), after = shell_of(d, out.data());
    const bool shell_changed = std::memcmp(before.data(), after.data(), sizeof(std::uint16_t) * std::size_t(after.size())) != 0;
    return py::make_tuple(out, after, shell_changed);
  });
  m.def("_edt_pass_x", [](const py::array& mask, double s2x) {
    const auto [d, p] = block_of<std::uint8_t>(mask);
    auto out = new_block<double>(d);
    {
      py::gil_scoped_release nogil;
      edt_pass_x(d, p, s2x, out.mutable_data());
    }
    return out;
  });
  m.def("_edt_pass_line", [](const py::array& d2, int axis, double s2) {
    const auto [d, p] = block_of<double>(d2);
    auto out = new_block<double>(d);
    {
      py::gil_scoped_release nogil;
      std::memcpy(out.mutable_data(), p, sizeof(double) * std::size_t(d[0]) * d[1] * d[2]);
      edt_pass_line(d, axis, s2, out.mutable_data());
    }
    return out;
  });
  m.def("_edt_finish", [](const py::array& d2) {
    const auto [d, p] = block_of<double>(d2);
    auto out = new_block<float>(d);
    {
      py::gil_scoped_release nogil;
      edt_finish(std::size_t(d[0]) * d[1] * d[2], p, out.mutable_data());
    }
    return out;
  });
  m.def("_chamfer_weights", [](const std::array<double, 3>& spacing) {
    const auto o = ChamferWeights::for_spacing(spacing).octant_weights();
    return std::vector<int>(o.begin(), o.end());
  });
  m.def("_check_chamfer_fits", [](const py::object& w, const Index3& lo, const Index3& hi) {
    check_chamfer_fits(weights_of(w), Box3{lo, hi});
  });
  m.def("_skeleton_block", [](const py::array& block, const Index3& origin, const Index3& dims, const py::object& spacing,
                              const py::object& origin_mm, const py::object& direction, const py::object& weights,
                              const py::object& thinness, bool lossless, const py::sequence& neighbour_dims,
                              const py::sequence& shells) {
    const Geometry g = geometry_for(dims, spacing, origin_mm, direction);
    const SkeletonOptions so = skeleton_options(thinness, lossless);
    // The block inside its halo (0, the background pad, past the grid), then its skeletal voxels.
    auto run = [&](auto zero, auto&& with_weights) {
      using T = decltype(zero);
      const auto [bd, p] = block_of<T>(block);
      const Halo<T> h = halo_of<T>(bd, neighbour_dims, shells);
      const Index3 pd{bd[0] + 2, bd[1] + 2, bd[2] + 2};
      std::vector<T> padded(std::size_t(pd[0]) * std::size_t(pd[1]) * std::size_t(pd[2]));
      py::gil_scoped_release nogil;
      block_with_halo(bd, p, h.shells, h.dims, zero, padded.data());
      return with_weights(pd, padded.data());
    };
    Skeleton s;
    if (weights.is_none()) {
      s = run(0.0, [&](const Index3& pd, const double* d2) { return skeleton_of_block(g, origin, pd, d2, so); });
    } else {
      const ChamferWeights cw = weights_of(weights);
      s = run(std::uint16_t(0), [&](const Index3& pd, const std::uint16_t* d) { return skeleton_of_block(g, origin, pd, d, cw, so); });
    }
    return skeleton_rows(s);
  });
  m.def("_check_block_options", [](const Index3& dims, const py::object& spacing, const py::object& weights,
                                   const py::object& thinness, bool lossless, double alpha, const py::object& cull) {
    const Geometry g = geometry_for(dims, spacing, py::none(), py::none());
    check_block_options(block_metric(g, weights), skeleton_options(thinness, lossless));
    tree_options(alpha, cull);
  });
  m.def("_tree_from_blocks", [](const py::list& parts, const Index3& dims, const py::object& spacing, const py::object& origin_mm,
                                const py::object& direction, const py::object& weights, const py::object& thinness,
                                bool lossless, double alpha, const py::object& cull, const std::string& name) {
    const Geometry g = geometry_for(dims, spacing, origin_mm, direction);
    const TreeOptions to = tree_options(alpha, cull);
    const Metric metric = block_metric(g, weights);
    const double tp = skeleton_options(thinness, lossless).resolve(metric).thinness;
    std::vector<Skeleton> blocks;
    blocks.reserve(parts.size());
    for (const auto& part : parts) {
      const auto t = part.cast<py::tuple>();
      const auto rows = t[0].cast<py::array_t<SkeletalRow, py::array::c_style | py::array::forcecast>>();
      Skeleton s;
      s.grid = g;
      s.metric = metric;
      s.thinness = tp;
      s.lossless = lossless;
      s.object_voxels = t[1].cast<std::size_t>();
      s.thinness_voxels = t[2].cast<std::size_t>();
      s.cmb_voxels = t[3].cast<std::size_t>();
      s.voxels.resize(std::size_t(rows.size()));
      const SkeletalRow* r = rows.data();
      for (std::size_t i = 0; i < s.voxels.size(); ++i)
        s.voxels[i] = {{r[i].voxel[0], r[i].voxel[1], r[i].voxel[2]}, r[i].dt, r[i].score, r[i].cmb};
      blocks.push_back(std::move(s));
    }
    return make_tree(interruptible([&](Progress& p) {
      return build_skeleton_tree(merge_block_skeletons(std::move(blocks), name), to, p);
    }));
  });
}

// Animation clips frame by frame.
void bind_clips(py::module_& m) {
  // animation clips (voxrig.dask's frames) ------------------------------------------------------
  // A clip of any skeleton, read once, retargeted onto any rig by name.
  py::class_<SourceClip>(m, "SourceClip", "A clip as its file describes it (voxrig.read_clip): any skeleton, any names.")
      .def_property_readonly("names", [](const SourceClip& c) { return c.names; })
      .def_property_readonly("parents", [](const SourceClip& c) { return c.parents; })
      .def_property_readonly("frames", [](const SourceClip& c) { return c.frames(); })
      .def_property_readonly("fps", [](const SourceClip& c) { return c.fps; })
      .def_property_readonly("source", [](const SourceClip& c) { return c.source; });
  m.def("read_clip", [](const std::string& path) {
    return interruptible([&](Progress&) { return read_bvh_clip(path); });
  }, py::arg("path"));
  m.def("_retarget", [](const Tree& rest, const SourceClip& src, const py::object& map) {
    RetargetOptions ro;
    if (!map.is_none()) ro.map = map.cast<JointMap>();
    Retargeted r = interruptible([&](Progress&) { return retarget(src, *rest.t, ro); });
    py::dict info;
    info["map"] = r.map;
    py::dict mapped;
    for (const auto& [a, b] : r.mapped) mapped[py::str(a)] = b;
    info["mapped"] = mapped;
    info["skipped"] = r.skipped;
    info["root_scale"] = r.root_scale;
    ImportedClip ic;
    ic.rig = std::move(r.rig);
    ic.clip = std::move(r.clip);
    return py::make_tuple(FrameClip{rest.t, std::move(ic)}, info);
  }, py::arg("rest"), py::arg("clip"), py::arg("map") = py::none());
  py::class_<FrameClip>(m, "_Clip", py::dynamic_attr())
      .def(py::init([](const Tree& rest, const std::string& path, double tolerance, double fps) {
             // As `voxrig animate --anim` reads it: exact for this rig's own files, else retargeted.
             return FrameClip{rest.t, interruptible([&](Progress&) {
                                return load_clip(path, *rest.t, tolerance, fps, std::nullopt, nullptr);
                              })};
           }),
           py::arg("rest"), py::arg("path"), py::arg("tolerance") = 2.0, py::arg("fps") = 0.0)
      .def_property_readonly("frames", [](const FrameClip& c) { return c.clip.clip.frames(); })
      .def_property_readonly("fps", [](const FrameClip& c) { return c.clip.clip.fps; })
      .def_property_readonly("joint_names", [](const FrameClip& c) {
        std::vector<std::string> n;
        for (const Joint& j : c.clip.rig.armature.joints) n.push_back(j.name);
        return n;
      })
      .def("bone_matrices", [](const FrameClip& c, int f) {
        // Each joint's bone at frame f as the 4x4 map from the rest world (mm) to the posed world.
        if (f < 0 || f >= c.clip.clip.frames())
          throw InvalidArgument("frame " + std::to_string(f) + " is outside the clip's " + std::to_string(c.clip.clip.frames()) + " frames");
        const BoneTransforms T = forward_kinematics(c.clip.rig.tree, c.clip.rig.armature, c.clip.clip.local[std::size_t(f)],
                                                    c.clip.clip.root[std::size_t(f)]);
        py::array_t<double> out({py::ssize_t(T.size()), py::ssize_t(4), py::ssize_t(4)});
        auto a = out.mutable_unchecked<3>();
        for (std::size_t j = 0; j < T.size(); ++j)
          for (int r = 0; r < 4; ++r)
            for (int k = 0; k < 4; ++k) a(py::ssize_t(j), r, k) = T[j].matrix()(r, k);
        return out;
      }, py::arg("frame"))
      .def("tree", [](const FrameClip& c, int f, bool blend) {
        return make_tree(interruptible([&](Progress&) { return c.tree(f, blend); }));
      }, py::arg("frame"), py::arg("blend") = false)
      .def("write_frame", [](const FrameClip& c, int f, const std::string& path, bool blend) {
        interruptible([&](Progress& p) {
          write_volume(path, c.regrown(f, blend, p).volume);
          return 0;
        });
      }, py::arg("frame"), py::arg("path"), py::arg("blend") = false)
      .def("render_frame", [](const FrameClip& c, int f, const std::string& path, bool blend, const std::string& mode, int width,
                              int height, double azimuth, double elevation) {
        AnimateOptions ao = FrameClip::options(blend);
        ao.render = render_options(mode, width, height, azimuth, elevation);
        ao.render.fit = Fit::grid;  // one camera for every frame
        ao.render.validate();
        interruptible([&](Progress& p) {
          write_png(path, frame_picture(c.regrown(f, blend, p), ao, ao.render, p));
          return 0;
        });
      }, py::arg("frame"), py::arg("path"), py::arg("blend"), py::arg("mode"), py::arg("width"), py::arg("height"),
         py::arg("azimuth"), py::arg("elevation"));
}

// Pictures.
void bind_render(py::module_& m) {
  // render -------------------------------------------------------------------------------------
  m.def("render", [](const Volume& v, const py::object& tree, const std::string& mode, int width, int height, double azimuth,
                     double elevation, const py::object& iso, const py::object& window) {
    RenderOptions o = render_options(mode, width, height, azimuth, elevation);
    o.iso = iso.is_none() ? default_iso(v.grid) : iso.cast<double>();
    if (!window.is_none()) {
      const auto w = window.cast<std::vector<double>>();
      if (w.size() != 2) throw InvalidArgument("window must be (low, high)");
      o.window = std::array<double, 2>{w[0], w[1]};
    }
    std::shared_ptr<const SkeletonTree> t;
    if (!tree.is_none()) t = tree.cast<const Tree&>().t;
    o.skeleton = t.get();
    o.validate();
    return rgba_owning(interruptible([&](Progress& p) { return voxrig::render(v.grid, o, p); }));
  }, py::arg("volume"), py::arg("tree"), py::arg("mode"), py::arg("width"), py::arg("height"), py::arg("azimuth"),
     py::arg("elevation"), py::arg("iso"), py::arg("window"));
}

}  // namespace

PYBIND11_MODULE(_voxrig, m) {
  m.doc() = "voxrig's native module (use the voxrig package, which documents every call)";
  register_errors(m);
  PYBIND11_NUMPY_DTYPE(NodeRow, voxel, position, world, dt, radius_mm, parent, cmb);

  m.def("set_memory_budget", [](std::uint64_t bytes) { set_memory_budget(bytes); });
  m.def("memory_budget", [] { return memory_budget(); });

  bind_volume(m);
  bind_volume_files(m);
  bind_distance_and_skeleton(m);
  bind_tree(m);
  bind_blocks(m);
  bind_clips(m);
  bind_render(m);
}
