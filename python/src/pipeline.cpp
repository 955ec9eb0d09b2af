// voxrig._voxrig: label maps (pipeline/labels.hpp).
#include "bindings.hpp"

namespace voxrig::bindings {

// skeleton_labels.
void bind_labels(py::module_& m) {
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

}

}  // namespace voxrig::bindings
