// voxrig._voxrig: label maps (pipeline/labels.hpp).
#include "bindings.hpp"

namespace voxrig::bindings {

namespace {

// The options of skeleton_labels() (voxrig/__init__.py), as a dict of its keywords.
LabelMapOptions label_options(const py::dict& o) {
  LabelMapOptions lo;
  const long long dust = o["dust"].cast<long long>();
  if (dust < 0) throw InvalidArgument("dust must be a number of voxels >= 0");
  lo.dust = std::uint64_t(dust);
  const double significance = o["significance"].cast<double>();
  if (o["centerline"].cast<bool>())
    lo.centerline = CenterlineTreeOptions{.significance = significance, .step = o["resample"].cast<double>()};
  lo.skeleton = skeleton_options(o["thinness"], o["lossless"].cast<bool>());
  lo.skeleton.metric = metric_kind(o["metric"].cast<std::string>());
  lo.tree = tree_options(o["alpha"].cast<double>(), o["cull_distance"]);
  if (!o["labels"].is_none()) lo.labels = LabelSet::parse(py::str(o["labels"]).cast<std::string>());
  lo.max_labels = o["max_labels"].cast<std::size_t>();
  if (o["rig"].cast<bool>()) {
    RigOptions ro;
    ro.significance = significance;
    ro.bones = o["bones"].cast<int>();
    ro.blend = o["blend"].cast<bool>();
    lo.rig = ro;
  }
  lo.validate();
  return lo;
}

// (trees: label -> Tree, skipped: label -> reason).
py::tuple trees_and_reasons(std::map<std::int64_t, LabelTree>&& trees) {
  py::dict out, skipped;
  for (auto& [label, t] : trees) {
    if (t.skipped.empty())
      out[py::int_(label)] = make_tree(std::move(t.tree));
    else
      skipped[py::int_(label)] = t.skipped;
  }
  return py::make_tuple(out, skipped);
}

}  // namespace

// skeleton_labels, and the steps voxrig.dask.skeleton_labels runs on chunks.
void bind_labels(py::module_& m) {
  m.def("skeleton_labels", [](const Volume& v, const py::dict& options) {
    const LabelMapOptions lo = label_options(options);
    return trees_and_reasons(interruptible([&](Progress& p) { return label_trees(v.grid, lo, p); }));
  }, py::arg("volume"), py::arg("options"));
  // A block's labels: (labels int64, voxels uint64, lo and hi int32 x first, full-grid indexes).
  m.def("_label_boxes", [](const Volume& block, const Index3& offset, std::size_t max_labels) {
    const std::vector<LabelEntry> e = interruptible([&](Progress&) { return label_entries(block.grid, max_labels); });
    py::array_t<std::int64_t> labels(py::ssize_t(e.size()));
    py::array_t<std::uint64_t> voxels(py::ssize_t(e.size()));
    py::array_t<std::int32_t> lo({py::ssize_t(e.size()), py::ssize_t(3)}), hi({py::ssize_t(e.size()), py::ssize_t(3)});
    for (std::size_t i = 0; i < e.size(); ++i) {
      labels.mutable_at(py::ssize_t(i)) = e[i].label;
      voxels.mutable_at(py::ssize_t(i)) = e[i].voxels;
      for (int a = 0; a < 3; ++a)
        lo.mutable_at(py::ssize_t(i), a) = e[i].box.lo[std::size_t(a)] + offset[std::size_t(a)],
        hi.mutable_at(py::ssize_t(i), a) = e[i].box.hi[std::size_t(a)] + offset[std::size_t(a)];
    }
    return py::make_tuple(labels, voxels, lo, hi);
  }, py::arg("block"), py::arg("offset"), py::arg("max_labels"));
  // The labels of a crop of a larger map (its voxel (0,0,0) at full-grid `offset`).
  m.def("_label_trees_in", [](const Volume& crop, const Index3& offset, const Index3& dims, const py::object& spacing,
                              const py::object& origin, const py::object& direction, const py::dict& options) {
    const LabelMapOptions lo = label_options(options);
    const Geometry g = geometry_for(dims, spacing, origin, direction);
    return trees_and_reasons(interruptible([&](Progress& p) { return label_trees_in(crop.grid, offset, g, lo, p); }));
  }, py::arg("crop"), py::arg("offset"), py::arg("dims"), py::arg("spacing"), py::arg("origin"), py::arg("direction"),
     py::arg("options"));
}

}  // namespace voxrig::bindings
