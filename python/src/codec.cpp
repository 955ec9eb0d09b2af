// voxrig._voxrig: compression (codec/vxs.hpp).
#include "bindings.hpp"

namespace voxrig::bindings {

// compress and decompress.
void bind_codec(py::module_& m) {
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

}

}  // namespace voxrig::bindings
