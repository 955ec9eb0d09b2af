// voxrig._voxrig: distance transforms (dt/).
#include "bindings.hpp"

namespace voxrig::bindings {

// distance.
void bind_distance(py::module_& m) {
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

}

}  // namespace voxrig::bindings
