// voxrig._voxrig: pictures (render/).
#include "bindings.hpp"

namespace voxrig::bindings {

// render.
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

}  // namespace voxrig::bindings
