// voxrig._voxrig: reading and writing volumes (io/).
#include "bindings.hpp"

namespace voxrig::bindings {

// read, write and write_vdb.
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

}  // namespace voxrig::bindings
