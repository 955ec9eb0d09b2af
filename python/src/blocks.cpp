// voxrig._voxrig: the block steps voxrig.dask runs on chunked volumes (core/block_halo.hpp, dt/, skeleton/; not public API).
#include "bindings.hpp"

namespace voxrig::bindings {

// The exact EDT of a chunked volume: the x and y passes in each block, z across blocks.
void bind_edt_blocks(py::module_& m) {
  m.def("_edt_codes_xy", [](const py::array& mask, const SquaredSpacing& s2) {
    const auto [d, p] = block_of<std::uint8_t>(mask);
    auto out = new_block<std::uint32_t>(d);
    {
      py::gil_scoped_release nogil;
      edt_codes_xy(d, p, s2, out.mutable_data());
    }
    return out;
  });
  m.def("_edt_z_from_codes", [](const py::sequence& pieces, const SquaredSpacing& s2, bool squared) -> py::array {
    // Whole z columns held by the slabs' pieces, in z order: views (x contiguous) or copies.
    std::vector<py::array_t<std::uint32_t>> keep;
    std::vector<CodeSlab> slabs;
    Index3 d{0, 0, 0};
    for (const auto& item : pieces) {
      if (!py::isinstance<py::array_t<std::uint32_t>>(item)) throw py::type_error("voxrig block: expected uint32 pieces");
      auto arr = py::reinterpret_borrow<py::array_t<std::uint32_t>>(item);
      constexpr py::ssize_t w = sizeof(std::uint32_t);
      if (arr.ndim() != 3 || arr.strides(2) != w || arr.strides(1) % w || arr.strides(0) % w)
        throw py::type_error("voxrig block: expected 3-D uint32 pieces, x contiguous");
      const Index3 n{int(arr.shape(2)), int(arr.shape(1)), int(arr.shape(0))};
      if (slabs.empty()) d = {n[0], n[1], 0};
      if (n[0] != d[0] || n[1] != d[1]) throw py::type_error("voxrig block: the pieces of a column differ in y or x");
      slabs.push_back({arr.data(), n[2], arr.strides(1) / w, arr.strides(0) / w});
      keep.push_back(std::move(arr));
      d[2] += n[2];
    }
    if (slabs.empty()) throw py::type_error("voxrig block: no pieces");
    if (squared) {
      auto out = new_block<double>(d);
      py::gil_scoped_release nogil;
      edt_z_from_codes(d, slabs, s2, out.mutable_data());
      return out;
    }
    auto out = new_block<float>(d);
    py::gil_scoped_release nogil;
    edt_z_from_codes(d, slabs, s2, out.mutable_data());
    return out;
  });
}

// The EDT by lines, for blocks whose lines are whole.
void bind_edt_lines(py::module_& m) {
  m.def("_edt_pass_x", [](const py::array& mask, double s2x) {
    const auto [d, p] = block_of<std::uint8_t>(mask);
    auto out = new_block<double>(d);
    {
      py::gil_scoped_release nogil;
      edt_pass_x(d, p, s2x, out.mutable_data());
    }
    return out;
  });
  m.def("_edt_pass_line", [](const py::array& d2, int axis, double s2) {
    const auto [d, p] = block_of<double>(d2);
    auto out = new_block<double>(d);
    {
      py::gil_scoped_release nogil;
      std::memcpy(out.mutable_data(), p, sizeof(double) * std::size_t(d[0]) * d[1] * d[2]);
      edt_pass_line(d, axis, s2, out.mutable_data());
    }
    return out;
  });
  m.def("_edt_finish", [](const py::array& d2) {
    const auto [d, p] = block_of<double>(d2);
    auto out = new_block<float>(d);
    {
      py::gil_scoped_release nogil;
      edt_finish(std::size_t(d[0]) * d[1] * d[2], p, out.mutable_data());
    }
    return out;
  });
}

// The chamfer DT: blocks with halos, rounds until nothing changes.
void bind_chamfer_blocks(py::module_& m) {
  m.def("_shell", [](const py::array& block) -> py::array {
    if (py::isinstance<py::array_t<double>>(block)) {
      const auto [d, p] = block_of<double>(block);
      return shell_of(d, p);
    }
    const auto [d, p] = block_of<std::uint16_t>(block);
    return shell_of(d, p);
  });
  m.def("_chamfer_start", [](const py::array& mask, const std::array<bool, 6>& at_grid_edge, const py::object& w) {
    const ChamferWeights cw = weights_of(w);
    const auto [d, p] = block_of<std::uint8_t>(mask);
    auto out = new_block<std::uint16_t>(d);
    std::optional<Box3> box;
    {
      py::gil_scoped_release nogil;
      box = chamfer_block_start(d, p, at_grid_edge, cw, out.mutable_data());
    }
    auto shell = shell_of(d, out.data());
    return py::make_tuple(out, shell, box ? py::object(py::make_tuple(box->lo, box->hi)) : py::object(py::none()));
  });
  m.def("_chamfer_round", [](const py::array& values, const py::object& w, const py::sequence& neighbour_dims,
                             const py::sequence& shells) {
    const ChamferWeights cw = weights_of(w);
    const auto [d, p] = block_of<std::uint16_t>(values);
    const Halo<std::uint16_t> h = halo_of<std::uint16_t>(d, neighbour_dims, shells);
    auto out = new_block<std::uint16_t>(d);  // its pages are only touched when the block changes
    bool changed;
    {
      py::gil_scoped_release nogil;
      changed = chamfer_block_relax(d, p, h.shells, h.dims, cw, out.mutable_data());
    }
    if (!changed) return py::make_tuple(values, shell_of(d, p), false);
    auto before = shell_of(d, p), after = shell_of(d, out.data());
    const bool shell_changed = std::memcmp(before.data(), after.data(), sizeof(std::uint16_t) * std::size_t(after.size())) != 0;
    return py::make_tuple(out, after, shell_changed);
  });
  m.def("_chamfer_weights", [](const std::array<double, 3>& spacing) {
    const auto o = ChamferWeights::for_spacing(spacing).octant_weights();
    return std::vector<int>(o.begin(), o.end());
  });
  m.def("_check_chamfer_fits", [](const py::object& w, const Index3& lo, const Index3& hi) {
    check_chamfer_fits(weights_of(w), Box3{lo, hi});
  });
}

// Skeletal voxels of a block, and the options' checks.
void bind_skeleton_blocks(py::module_& m) {
  m.def("_skeleton_block", [](const py::array& block, const Index3& origin, const Index3& dims, const py::object& spacing,
                              const py::object& origin_mm, const py::object& direction, const py::object& weights,
                              const py::object& thinness, bool lossless, const py::sequence& neighbour_dims,
                              const py::sequence& shells) {
    const Geometry g = geometry_for(dims, spacing, origin_mm, direction);
    const SkeletonOptions so = skeleton_options(thinness, lossless);
    // The block inside its halo (0, the background pad, past the grid), then its skeletal voxels.
    auto run = [&](auto zero, auto&& with_weights) {
      using T = decltype(zero);
      const auto [bd, p] = block_of<T>(block);
      const Halo<T> h = halo_of<T>(bd, neighbour_dims, shells);
      const Index3 pd{bd[0] + 2, bd[1] + 2, bd[2] + 2};
      std::vector<T> padded(std::size_t(pd[0]) * std::size_t(pd[1]) * std::size_t(pd[2]));
      py::gil_scoped_release nogil;
      block_with_halo(bd, p, h.shells, h.dims, zero, padded.data());
      return with_weights(pd, padded.data());
    };
    Skeleton s;
    if (weights.is_none()) {
      s = run(0.0, [&](const Index3& pd, const double* d2) { return skeleton_of_block(g, origin, pd, d2, so); });
    } else {
      const ChamferWeights cw = weights_of(weights);
      s = run(std::uint16_t(0), [&](const Index3& pd, const std::uint16_t* d) { return skeleton_of_block(g, origin, pd, d, cw, so); });
    }
    return skeleton_rows(s);
  });
  m.def("_check_block_options", [](const Index3& dims, const py::object& spacing, const py::object& weights,
                                   const py::object& thinness, bool lossless, double alpha, const py::object& cull) {
    const Geometry g = geometry_for(dims, spacing, py::none(), py::none());
    check_block_options(block_metric(g, weights), skeleton_options(thinness, lossless));
    tree_options(alpha, cull);
  });
}

// The tree of every block's skeletal voxels: one exact MST, as in memory.
void bind_tree_blocks(py::module_& m) {
  m.def("_tree_from_blocks", [](const py::list& parts, const Index3& dims, const py::object& spacing, const py::object& origin_mm,
                                const py::object& direction, const py::object& weights, const py::object& thinness,
                                bool lossless, double alpha, const py::object& cull, const std::string& name) {
    const Geometry g = geometry_for(dims, spacing, origin_mm, direction);
    const TreeOptions to = tree_options(alpha, cull);
    const Metric metric = block_metric(g, weights);
    const double tp = skeleton_options(thinness, lossless).resolve(metric).thinness;
    std::vector<Skeleton> blocks;
    blocks.reserve(parts.size());
    for (const auto& part : parts) {
      const auto t = part.cast<py::tuple>();
      const auto rows = t[0].cast<py::array_t<SkeletalRow, py::array::c_style | py::array::forcecast>>();
      Skeleton s;
      s.grid = g;
      s.metric = metric;
      s.thinness = tp;
      s.lossless = lossless;
      s.object_voxels = t[1].cast<std::size_t>();
      s.thinness_voxels = t[2].cast<std::size_t>();
      s.cmb_voxels = t[3].cast<std::size_t>();
      s.voxels.resize(std::size_t(rows.size()));
      const SkeletalRow* r = rows.data();
      for (std::size_t i = 0; i < s.voxels.size(); ++i)
        s.voxels[i] = {{r[i].voxel[0], r[i].voxel[1], r[i].voxel[2]}, r[i].dt, r[i].score, r[i].cmb};
      blocks.push_back(std::move(s));
    }
    return make_tree(interruptible([&](Progress& p) {
      return build_skeleton_tree(merge_block_skeletons(std::move(blocks), name), to, p);
    }));
  });
}

// Every block step.
void bind_blocks(py::module_& m) {
  // blocks of chunked volumes (voxrig.dask; not public API) ----------------------------------------
  PYBIND11_NUMPY_DTYPE(SkeletalRow, voxel, dt, score, cmb);
  bind_edt_blocks(m);
  bind_edt_lines(m);
  bind_chamfer_blocks(m);
  bind_skeleton_blocks(m);
  bind_tree_blocks(m);
}

}  // namespace voxrig::bindings
