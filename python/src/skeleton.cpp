// voxrig._voxrig: skeletons and their trees (skeleton/, tree/).
#include "bindings.hpp"

namespace voxrig::bindings {

// skeleton.
void bind_skeleton(py::module_& m) {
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

}

}  // namespace voxrig::bindings
