// voxrig._voxrig: the Volume class (core/grid.hpp).
#include "bindings.hpp"

namespace voxrig::bindings {

// The Volume class: an array and its geometry.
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

}  // namespace voxrig::bindings
