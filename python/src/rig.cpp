// voxrig._voxrig: rigs (rig/).
#include "bindings.hpp"

namespace voxrig::bindings {

// rig.
void bind_rig(py::module_& m) {
  m.def("rig", [](const Volume& v, const py::object& thinness, double alpha, bool lossless, const std::string& metric,
                  const py::object& threshold, const py::object& label, double significance, int bones, bool blend,
                  const std::string& templ, const std::string& frame, int fill_cavities, const std::string& denoise,
                  const std::string& detail) {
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
    ro.fill_cavities = fill_cavities;
    ro.denoise = parse_denoise(denoise);
    if (detail != "body" && detail != "hands") throw InvalidArgument("detail must be 'body' or 'hands', not '" + detail + "'");
    ro.hands = detail == "hands";
    ro.validate();
    const SegmentRule rule = rule_for(threshold, label);
    return make_tree(interruptible([&](Progress& p) {
      Mask mask = mask_of(v.grid, rule, is_bool);
      const ResolvedSkeleton rs = so.resolve(mask.geometry());  // the one check, before the DT
      return rig_from_mask(std::move(mask), rs, to, ro, p, nullptr, nullptr, "the array");
    }));
  }, py::arg("volume"), py::arg("thinness"), py::arg("alpha"), py::arg("lossless"), py::arg("metric"), py::arg("threshold"),
     py::arg("label"), py::arg("significance"), py::arg("bones"), py::arg("blend"), py::arg("template") = "auto",
     py::arg("frame") = "fit", py::arg("fill_cavities") = RigOptions{}.fill_cavities, py::arg("denoise") = "auto",
     py::arg("detail") = "body");
}

}  // namespace voxrig::bindings
