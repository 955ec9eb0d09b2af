#pragma once
// What every binding file of voxrig._voxrig shares: the conversions between numpy arrays and
// voxrig's grids, the Volume and Tree wrappers, errors as Python exceptions, and calls without
// the GIL with Ctrl-C (interruptible()). See module.cpp for the conventions.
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

namespace voxrig::bindings {


// ---- errors ------------------------------------------------------------------------------------

inline PyObject* g_error = nullptr;
inline PyObject* g_invalid_argument = nullptr;
inline PyObject* g_invalid_data = nullptr;
inline PyObject* g_io_error = nullptr;
inline PyObject* g_over_budget = nullptr;

inline PyObject* new_exception(py::module_& m, const char* name, PyObject* bases, const char* doc) {
  const std::string full = std::string("voxrig.") + name;
  PyObject* e = PyErr_NewExceptionWithDoc(full.c_str(), doc, bases, nullptr);
  if (!e) throw py::error_already_set();
  m.add_object(name, py::handle(e));
  return e;
}

inline void register_errors(py::module_& m) {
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
inline struct sigaction g_python_sigint {};

extern "C" inline void on_sigint_during_call(int sig) {
  request_stop();
  if (g_python_sigint.sa_handler != SIG_DFL && g_python_sigint.sa_handler != SIG_IGN) g_python_sigint.sa_handler(sig);
}

inline bool on_main_thread() {
  static const unsigned long main_id = py::module_::import("threading").attr("main_thread")().attr("ident").cast<unsigned long>();
  return PyThread_get_thread_ident() == main_id;
}

// Runs f(progress) with the GIL released (other Python threads run meanwhile; two threads may call
// voxrig at once) on the calling thread, with Ctrl-C as above on the main thread.
template <class F>
inline auto interruptible(F&& f) {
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

inline std::array<double, 3> triple(const py::handle& h, const char* what) {
  const auto v = h.cast<std::vector<double>>();
  if (v.size() != 3) throw InvalidArgument(std::string(what) + " must have 3 values (x, y, z), not " + std::to_string(v.size()));
  return {v[0], v[1], v[2]};
}

inline Geometry geometry_for(const Index3& dims, const py::object& spacing, const py::object& origin, const py::object& direction) {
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
inline AnyGrid borrow_as(const py::array& a, const Geometry& g) {
  auto keeper = std::make_shared<py::object>(a);  // holds the array; released with the GIL held
  std::shared_ptr<const void> hold(keeper.get(), [keeper](const void*) mutable {
    py::gil_scoped_acquire gil;
    keeper.reset();
  });
  return Grid<T>::borrow(g, static_cast<T*>(const_cast<void*>(a.data())), std::move(hold));
}

inline Index3 dims_of(const py::array& a) {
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
inline AnyGrid grid_of(const py::array& a, const Geometry& g) {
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

inline const void* data_of(const AnyGrid& g) {
  return std::visit([](const auto& x) -> const void* { return x.data(); }, g);
}

// ---- arrays out: owning the C++ buffer ----------------------------------------------------------

template <class T>
inline py::array array_owning(Grid<T>&& grid) {
  auto* held = new Grid<T>(std::move(grid));
  py::capsule owner(held, [](void* p) { delete static_cast<Grid<T>*>(p); });
  const Index3 d = held->dims();
  return py::array_t<T>({py::ssize_t(d[2]), py::ssize_t(d[1]), py::ssize_t(d[0])}, held->data(), owner);
}

inline py::array array_owning(AnyGrid&& g) {
  return std::visit([](auto&& x) { return array_owning(std::move(x)); }, std::move(g));
}

// ---- the Volume: a grid and its geometry ----------------------------------------------------------

struct Volume {
  AnyGrid grid;
  py::object array;  // the numpy array over grid's buffer (borrowed in, or owning out)
};

inline Volume volume_from_array(const py::array& a, const py::object& spacing, const py::object& origin, const py::object& direction) {
  const Geometry g = geometry_for(dims_of(a), spacing, origin, direction);
  return Volume{grid_of(a, g), a};
}

inline Volume volume_owning(AnyGrid&& g) {
  Volume v;
  v.grid = std::move(g);
  // Volume.array views this grid, with the Python Volume object as the array's base.
  return v;
}

inline py::array view_of(Volume& v, py::handle owner) {
  return std::visit(
      [&](auto& x) -> py::array {
        using T = typename std::decay_t<decltype(x)>::value_type;
        const Index3 d = x.dims();
        return py::array_t<T>({py::ssize_t(d[2]), py::ssize_t(d[1]), py::ssize_t(d[0])}, x.data(), owner);
      },
      v.grid);
}

inline py::tuple tuple3(const std::array<double, 3>& a) { return py::make_tuple(a[0], a[1], a[2]); }

// ---- segmentation for the mask-taking calls ----------------------------------------------------------

inline SegmentRule rule_for(const py::object& threshold, const py::object& label) {
  SourceRequest req;
  if (!threshold.is_none()) req.threshold = threshold.cast<double>();
  if (!label.is_none()) req.label = label.cast<double>();
  return source_for(req).rule;
}

// A volume made from a numpy bool array (its bytes are 0 and 1: a mask as it is).
inline bool is_bool_volume(const Volume& v) { return v.array && py::array(v.array).dtype().kind() == 'b'; }

// Whether every byte is 0 or 1 (a uint8 array that is already a mask), 64 at a time.
inline bool zero_one(const std::uint8_t* d, std::size_t n) {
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
inline Mask mask_of(const AnyGrid& g, const SegmentRule& rule, bool is_bool) {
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

inline py::array nodes_of(const SkeletonTree& t) {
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

inline py::object json_to_py(const nlohmann::json& j) { return py::module_::import("json").attr("loads")(j.dump()); }
inline nlohmann::json py_to_json(const py::handle& o) {
  return nlohmann::json::parse(py::module_::import("json").attr("dumps")(o).cast<std::string>());
}

inline Tree make_tree(SkeletonTree&& t) { return Tree{std::make_shared<const SkeletonTree>(std::move(t))}; }

// ---- rendering ---------------------------------------------------------------------------------

inline py::array rgba_owning(const Image& img) {
  auto* px = new std::vector<std::uint8_t>(std::size_t(img.width) * std::size_t(img.height) * 4);
  for (std::size_t i = 0, n = std::size_t(img.width) * std::size_t(img.height); i < n; ++i) {
    std::memcpy(px->data() + 4 * i, img.rgb.data() + 3 * i, 3);
    (*px)[4 * i + 3] = 255;
  }
  py::capsule owner(px, [](void* p) { delete static_cast<std::vector<std::uint8_t>*>(p); });
  return py::array_t<std::uint8_t>({py::ssize_t(img.height), py::ssize_t(img.width), py::ssize_t(4)}, px->data(), owner);
}

inline RenderMode render_mode(const std::string& s) {
  if (s == "shaded") return RenderMode::shaded;
  if (s == "mip") return RenderMode::mip;
  if (s == "dvr") return RenderMode::dvr;
  throw InvalidArgument("mode must be 'shaded', 'mip' or 'dvr', not '" + s + "'");
}

inline MetricKind metric_kind(const std::string& s) { return parse_metric_kind(s); }

// ---- blocks of chunked volumes (voxrig.dask) ---------------------------------------------------------

// A C-contiguous 3-D array of T as a block: its dims (x, y, z) and data. Blocks come from
// voxrig.dask, which hands over arrays of the right dtype; anything else is a programming error.
template <class T>
inline std::pair<Index3, const T*> block_of(const py::array& a) {
  if (!py::isinstance<py::array_t<T>>(a) || a.ndim() != 3 || !(a.flags() & py::array::c_style))
    throw py::type_error("voxrig block: expected a C-contiguous 3-D array of " + std::string(py::str(py::dtype::of<T>())));
  return {{int(a.shape(2)), int(a.shape(1)), int(a.shape(0))}, static_cast<const T*>(a.data())};
}

template <class T>
inline py::array_t<T> new_block(const Index3& d) {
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
inline Halo<T> halo_of(const Index3& d, const py::sequence& neighbour_dims, const py::sequence& shells) {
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
inline py::array_t<T> shell_of(const Index3& d, const T* values) {
  py::array_t<T> out(py::ssize_t(block_shell_size(d)));
  block_shell(d, values, out.mutable_data());
  return out;
}

inline ChamferWeights weights_of(const py::object& o) {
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

inline py::tuple skeleton_rows(const Skeleton& s) {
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
inline SkeletonOptions skeleton_options(const py::object& thinness, bool lossless) {
  SkeletonOptions so;
  if (!thinness.is_none()) so.thinness = thinness.cast<double>();
  so.lossless = lossless;
  return so;
}

inline TreeOptions tree_options(double alpha, const py::object& cull) {
  TreeOptions to;
  to.alpha = alpha;
  if (!cull.is_none()) to.cull_distance = cull.cast<double>();
  to.validate();
  return to;
}

// The metric of a chunked call: the chamfer mask voxrig.dask chose (its 7 weights), or, with no
// weights, the Euclidean metric of grid g.
inline Metric block_metric(const Geometry& g, const py::object& weights) {
  if (weights.is_none()) return Metric::for_grid(MetricKind::euclidean, g);
  return Metric{.kind = MetricKind::chamfer, .weights = weights_of(weights)};
}

// The camera and picture keywords of the render calls.
inline RenderOptions render_options(const std::string& mode, int width, int height, double azimuth, double elevation) {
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


// ---- the binding functions, one file per library area (as src/ is laid out) ---------------------

void bind_volume(py::module_& m);         // core.cpp: the Volume class
void bind_volume_files(py::module_& m);   // io.cpp: read, write, write_vdb
void bind_codec(py::module_& m);          // codec.cpp: compress, decompress
void bind_distance(py::module_& m);       // dt.cpp
void bind_skeleton(py::module_& m);       // skeleton.cpp
void bind_labels(py::module_& m);         // pipeline.cpp: skeleton_labels
void bind_rig(py::module_& m);            // rig.cpp
void bind_tree(py::module_& m);           // tree.cpp: the Tree class, read_tree
void bind_blocks(py::module_& m);         // blocks.cpp: voxrig.dask's block steps
void bind_clips(py::module_& m);          // interchange.cpp: clips and retargeting
void bind_render(py::module_& m);         // render.cpp

}  // namespace voxrig::bindings
