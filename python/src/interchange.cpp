// voxrig._voxrig: animation clips and retargeting (interchange/, pose/animation.hpp).
#include "bindings.hpp"

namespace voxrig::bindings {

// A clip as its file describes it, and its retargeting onto a rig.
void bind_source_clips(py::module_& m) {
  // animation clips (voxrig.dask's frames) ------------------------------------------------------
  // A clip of any skeleton, read once, retargeted onto any rig by name.
  py::class_<SourceClip>(m, "SourceClip", "A clip as its file describes it (voxrig.read_clip): any skeleton, any names.")
      .def_property_readonly("names", [](const SourceClip& c) { return c.names; })
      .def_property_readonly("parents", [](const SourceClip& c) { return c.parents; })
      .def_property_readonly("frames", [](const SourceClip& c) { return c.frames(); })
      .def_property_readonly("fps", [](const SourceClip& c) { return c.fps; })
      .def_property_readonly("source", [](const SourceClip& c) { return c.source; });
  m.def("read_clip", [](const std::string& path) {
    return interruptible([&](Progress&) { return read_bvh_clip(path); });
  }, py::arg("path"));
  m.def("_retarget", [](const Tree& rest, const SourceClip& src, const py::object& map) {
    RetargetOptions ro;
    if (!map.is_none()) ro.map = map.cast<JointMap>();
    Retargeted r = interruptible([&](Progress&) { return retarget(src, *rest.t, ro); });
    py::dict info;
    info["map"] = r.map;
    py::dict mapped;
    for (const auto& [a, b] : r.mapped) mapped[py::str(a)] = b;
    info["mapped"] = mapped;
    info["skipped"] = r.skipped;
    info["root_scale"] = r.root_scale;
    ImportedClip ic;
    ic.rig = std::move(r.rig);
    ic.clip = std::move(r.clip);
    return py::make_tuple(FrameClip{rest.t, std::move(ic)}, info);
  }, py::arg("rest"), py::arg("clip"), py::arg("map") = py::none());
}

// A clip frame by frame, on one rig.
void bind_frame_clips(py::module_& m) {
  py::class_<FrameClip>(m, "_Clip", py::dynamic_attr())
      .def(py::init([](const Tree& rest, const std::string& path, double tolerance, double fps) {
             // As `voxrig animate --anim` reads it: exact for this rig's own files, else retargeted.
             return FrameClip{rest.t, interruptible([&](Progress&) {
                                return load_clip(path, *rest.t, tolerance, fps, std::nullopt, nullptr);
                              })};
           }),
           py::arg("rest"), py::arg("path"), py::arg("tolerance") = 2.0, py::arg("fps") = 0.0)
      .def_property_readonly("frames", [](const FrameClip& c) { return c.clip.clip.frames(); })
      .def_property_readonly("fps", [](const FrameClip& c) { return c.clip.clip.fps; })
      .def_property_readonly("joint_names", [](const FrameClip& c) {
        std::vector<std::string> n;
        for (const Joint& j : c.clip.rig.armature.joints) n.push_back(j.name);
        return n;
      })
      .def("bone_matrices", [](const FrameClip& c, int f) {
        // Each joint's bone at frame f as the 4x4 map from the rest world (mm) to the posed world.
        if (f < 0 || f >= c.clip.clip.frames())
          throw InvalidArgument("frame " + std::to_string(f) + " is outside the clip's " + std::to_string(c.clip.clip.frames()) + " frames");
        const BoneTransforms T = forward_kinematics(c.clip.rig.tree, c.clip.rig.armature, c.clip.clip.local[std::size_t(f)],
                                                    c.clip.clip.root[std::size_t(f)]);
        py::array_t<double> out({py::ssize_t(T.size()), py::ssize_t(4), py::ssize_t(4)});
        auto a = out.mutable_unchecked<3>();
        for (std::size_t j = 0; j < T.size(); ++j)
          for (int r = 0; r < 4; ++r)
            for (int k = 0; k < 4; ++k) a(py::ssize_t(j), r, k) = T[j].matrix()(r, k);
        return out;
      }, py::arg("frame"))
      .def("tree", [](const FrameClip& c, int f, bool blend) {
        return make_tree(interruptible([&](Progress&) { return c.tree(f, blend); }));
      }, py::arg("frame"), py::arg("blend") = false)
      .def("write_frame", [](const FrameClip& c, int f, const std::string& path, bool blend) {
        interruptible([&](Progress& p) {
          write_volume(path, c.regrown(f, blend, p).volume);
          return 0;
        });
      }, py::arg("frame"), py::arg("path"), py::arg("blend") = false)
      .def("render_frame", [](const FrameClip& c, int f, const std::string& path, bool blend, const std::string& mode, int width,
                              int height, double azimuth, double elevation) {
        AnimateOptions ao = FrameClip::options(blend);
        ao.render = render_options(mode, width, height, azimuth, elevation);
        ao.render.fit = Fit::grid;  // one camera for every frame
        ao.render.validate();
        interruptible([&](Progress& p) {
          write_png(path, frame_picture(c.regrown(f, blend, p), ao, ao.render, p));
          return 0;
        });
      }, py::arg("frame"), py::arg("path"), py::arg("blend"), py::arg("mode"), py::arg("width"), py::arg("height"),
         py::arg("azimuth"), py::arg("elevation"));
}

// Every clip binding.
void bind_clips(py::module_& m) {
  bind_source_clips(m);
  bind_frame_clips(m);
}

}  // namespace voxrig::bindings
