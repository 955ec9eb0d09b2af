// voxrig._voxrig: the Tree class and tree files (tree/, pose/, regrow/).
#include "bindings.hpp"

namespace voxrig::bindings {

// The tree's fields.
void bind_tree_fields(py::class_<Tree>& cls) {
  cls.def_property_readonly("nodes", [](const Tree& t) { return nodes_of(*t.t); })
      .def("__len__", [](const Tree& t) { return t.t->nodes.size(); })
      .def_property_readonly("root", [](const Tree& t) { return t.t->root; })
      .def_property_readonly("roots", [](const Tree& t) { return t.t->roots; })
      .def_property_readonly("metric", [](const Tree& t) { return t.t->metric.name(); })
      .def_property_readonly("dt_unit", [](const Tree& t) { return t.t->metric.dt_unit(); })
      .def_property_readonly("unit_mm", [](const Tree& t) { return t.t->metric.unit_mm(t.t->grid); })
      .def_property_readonly("thinness", [](const Tree& t) { return t.t->thinness; })
      .def_property_readonly("alpha", [](const Tree& t) { return t.t->alpha; })
      .def_property_readonly("lossless", [](const Tree& t) { return t.t->lossless; })
      .def_property_readonly("object_voxels", [](const Tree& t) { return t.t->object_voxels; })
      .def_property_readonly("total_weight", [](const Tree& t) { return t.t->total_weight; })
      .def_property_readonly("is_rig", [](const Tree& t) { return t.t->rig.has_value(); });
}

// Rigs, joints and names.
void bind_tree_rig(py::class_<Tree>& cls) {
  cls.def("rig", [](const Tree& t, double significance, int bones, bool blend, const std::string& templ) {
        RigOptions ro;
        ro.significance = significance;
        ro.bones = bones;
        ro.blend = blend;
        ro.templ = parse_rig_template(templ);
        return make_tree(interruptible([&](Progress& p) { return build_rig(*t.t, ro, nullptr, p); }));
      }, py::arg("significance") = 1.0, py::arg("bones") = 48, py::arg("blend") = true, py::arg("template") = "auto")
      .def_property_readonly("shape", [](const Tree& t) {
        const Index3 d = t.t->grid.dims;
        return py::make_tuple(d[2], d[1], d[0]);
      })
      .def_property_readonly("spacing", [](const Tree& t) { return tuple3(t.t->grid.spacing); })
      .def_property_readonly("origin", [](const Tree& t) { return tuple3(t.t->grid.origin); })
      .def("joints", [](const Tree& t, double tolerance) {
        ArmatureOptions ao;
        ao.tolerance = tolerance;
        return json_to_py(joints_json(*t.t, build_armature(*t.t, ao)));
      }, py::arg("tolerance") = 2.0)
      .def_property_readonly("template", [](const Tree& t) {
        if (!t.t->rig) return std::string("none");
        return std::string(to_string(interchange::template_of(build_armature(*t.t, {}))));
      })
      .def("bone_names", [](const Tree& t, const std::string& naming, double tolerance) {
        if (naming != "rigify" && naming != "mixamo") throw InvalidArgument("naming must be 'rigify' or 'mixamo', not '" + naming + "'");
        ArmatureOptions ao;
        ao.tolerance = tolerance;
        return interchange::bone_names(build_armature(*t.t, ao), naming == "mixamo" ? BoneNaming::mixamo : BoneNaming::rigify);
      }, py::arg("naming") = "rigify", py::arg("tolerance") = 2.0);
}

// The ball shape a tree regrows with: "chamfer" (its metric's mask) or "euclidean".
static BallShape ball_shape(const Tree& t, const std::string& ball) {
  if (t.t->metric.kind == MetricKind::euclidean && ball == "chamfer")
    throw InvalidArgument("this tree has Euclidean radii (mm): it regrows Euclidean balls only");
  if (ball != "chamfer" && ball != "euclidean") throw InvalidArgument("ball must be 'chamfer' or 'euclidean', not '" + ball + "'");
  return ball == "euclidean" ? BallShape::euclidean : BallShape::chamfer345;
}

// Poses, regrowth and files.
void bind_tree_pose(py::class_<Tree>& cls) {
  cls.def("pose", [](const Tree& t, const py::object& pose, double tolerance, bool blend) {
        const Pose p = parse_pose(py_to_json(pose), "pose");
        PoseOptions po;
        po.tolerance = tolerance;
        po.blend = blend;
        return make_tree(interruptible([&](Progress&) { return apply_pose(*t.t, p, po); }));
      }, py::arg("pose"), py::arg("tolerance") = 2.0, py::arg("blend") = false)
      .def("regrow", [](const Tree& t, const std::string& ball, int level) {
        const RegrowOptions opt{.shape = ball_shape(t, ball), .level = level};
        return volume_owning(interruptible([&](Progress& p) { return AnyGrid(reconstruct(*t.t, opt, p)); }));
      }, py::arg("ball") = "chamfer", py::arg("level") = 1)
      .def("rest_object", [](const Tree& t, const std::string& ball) {
        const RegrowOptions opt{.shape = ball_shape(t, ball)};
        return volume_owning(interruptible([&](Progress&) { return AnyGrid(rest_object(*t.t, opt)); }));
      }, py::arg("ball") = "chamfer")
      .def("regrow_values", [](const Tree& t, const Volume& rest, bool forward, double background, bool labels, int level,
                               const Volume* rest_obj) {
        const Mask* ro = nullptr;
        if (rest_obj) {
          ro = std::get_if<Mask>(&rest_obj->grid);
          if (!ro) throw InvalidArgument("rest_object must be a mask (uint8), as Tree.rest_object() returns");
        }
        GreyOptions go{.mapping = forward ? ValueMapping::forward : ValueMapping::inverse, .background = background,
                       .labels = labels, .regrow = {.level = level}, .rest_object = ro};
        auto [values, object] = interruptible([&](Progress& p) {
          Mask obj;
          AnyGrid v = regrow_values(*t.t, rest.grid, go, p, &obj);
          return std::pair<AnyGrid, Mask>(std::move(v), std::move(obj));
        });
        return py::make_tuple(volume_owning(std::move(values)), volume_owning(AnyGrid(std::move(object))));
      }, py::arg("rest"), py::arg("forward") = false, py::arg("background") = 0.0, py::arg("labels") = false,
         py::arg("level") = 1, py::arg("rest_object") = py::none())
      .def("to_json", [](const Tree& t, const std::filesystem::path& path) { write_tree(path, *t.t); }, py::arg("path"))
      .def("to_swc", [](const Tree& t, const std::filesystem::path& path) { write_swc(path, *t.t); }, py::arg("path"))
      .def("_json", [](const Tree& t) { return json_to_py(tree_to_json(*t.t)); })
      .def(py::pickle([](const Tree& t) { return py::bytes(tree_to_json(*t.t).dump()); },
                      [](const py::bytes& b) {
                        return make_tree(tree_from_json(nlohmann::json::parse(std::string(b)), "a pickled voxrig.Tree"));
                      }));
;
}

// The Tree class and read_tree.
void bind_tree(py::module_& m) {
  // Tree ---------------------------------------------------------------------------------------
  py::class_<Tree> cls(m, "Tree", R"doc(A skeleton tree: the skeletal voxels, joined by the exact minimum spanning tree.

nodes is a structured array, one row per node: voxel (int32 x, y, z: the rest voxel), position
(float64 x, y, z in index space: the posed centre), world (mm), dt (the radius in the metric's
unit), radius_mm, parent (-1 at a root) and cmb (a centre of a maximal ball). Also: root, roots,
metric, dt_unit, unit_mm (mm per unit), thinness, alpha, lossless, object_voxels, total_weight,
shape (nz, ny, nx), spacing, origin (x first).

Methods: joints(tolerance=2.0), the armature's joints as `voxrig joints --json` lists them (a
rig's joints, with their limits, for a rig); rig(significance=1.0, bones=48, blend=True), the rig
of this tree alone (voxrig rig TREE.json: bridges interpolated; voxrig.rig(mask) bridges through
the object); is_rig;
pose(pose, tolerance=2.0, blend=False), a new tree, pose a dict in the pose-file vocabulary;
regrow(ball="chamfer", level=1), the object rebuilt from the balls (a Volume of 0/1 uint8; level
L > 1: a preview on every L-th voxel, L times the spacing, exactly the full regrowth there for a
power of two and the <3,4,5> or Euclidean metric);
regrow_values(rest, forward=False, background=0.0, labels=False, level=1, rest_object=None), the
rest volume's grey values carried onto this (posed) tree as `voxrig reconstruct --values` carries
them (labels=True: a label map, carried without blending, as --labels), and the object: (values,
mask); level as regrow's; rest_object: rest_object()'s mask, computed once for many poses;
rest_object(ball="chamfer"), the tree's regrowth with every node at its rest voxel;
to_json(path); to_swc(path); to_networkx().)doc");
  bind_tree_fields(cls);
  bind_tree_rig(cls);
  bind_tree_pose(cls);
  m.def("read_tree", [](const std::string& path) { return make_tree(interruptible([&](Progress&) { return read_tree(path); })); },
        py::arg("path"));
}

}  // namespace voxrig::bindings
