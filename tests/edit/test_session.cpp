// The editing session against the library calls it stands for: counts, poses, undo/redo,
// keyframes, files; and the surface mesh.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>

#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/edit/mesh.hpp"
#include "voxrig/edit/session.hpp"
#include "voxrig/generate/shapes.hpp"
#include "voxrig/io/volume_io.hpp"
#include "voxrig/pose/animation.hpp"
#include "voxrig/pose/limb.hpp"
#include "voxrig/tree/tree_io.hpp"
#include "voxrig/showcase/walk.hpp"

using namespace voxrig;
using json = nlohmann::json;
namespace fs = std::filesystem;

namespace {

struct InsectFile {
  fixtures::TempDir dir{"edit"};
  fs::path file = dir / "insect.nrrd";
  InsectFile() { write_volume(file, AnyGrid(generate_insect().mask)); }
  EditOptions options() const {
    EditOptions o;
    o.out_dir = dir.path();
    return o;
  }
};

// The library's answer for the same parameters: skeleton -> tree -> regrowth -> quality.
Quality reference_quality(const fs::path& file, double tp, bool lossless, std::size_t* skeletal) {
  const Mask m = mask_from_source(VolumeSource{file.string()});
  const Skeleton s = skeleton_from_mask(m, {.thinness = tp, .lossless = lossless});
  *skeletal = s.voxels.size();
  return compare(m, reconstruct(build_skeleton_tree(s)));
}


// A limb of the session's tree: node `child` and its parent.
std::pair<int, int> a_limb(const EditSession& s, int child = 10) {
  const json t = s.tree("rest");
  return {t["parent"][std::size_t(child)].get<int>(), child};
}

}  // namespace

TEST(EditSession, CountsAreThePipelines) {
  InsectFile in;
  EditSession s(VolumeSource{in.file.string()}, in.options());
  for (double tp : {2.0, 2.6}) {
    for (bool ll : {false, true}) {
      const json st = s.set_skeleton({{"thinness", tp}, {"lossless", ll}});
      std::size_t skeletal = 0;
      const Quality q = reference_quality(in.file, tp, ll, &skeletal);
      EXPECT_EQ(st["counts"]["skeletal_voxels"], skeletal) << tp << " " << ll;
      EXPECT_EQ(st["counts"]["missing"], q.missing);
      EXPECT_EQ(st["counts"]["extra"], q.extra);
      EXPECT_DOUBLE_EQ(st["counts"]["dice"].get<double>(), q.dice);
      EXPECT_EQ(st["counts"]["posed_voxels"], q.rebuilt);  // no pose yet
      if (ll) {
        EXPECT_EQ(q.missing, 0u);
      }
    }
  }
}

TEST(EditSession, RotationRegrowsWhatApplyPoseAndReconstructGive) {
  InsectFile in;
  EditSession s(VolumeSource{in.file.string()}, in.options());
  const SkeletonTree rest = build_skeleton_tree(skeleton_from_mask(mask_from_source(VolumeSource{in.file.string()}), {}));
  const auto leg = generate_insect().legs.front();
  const LimbChoice limb = find_limb(rest, leg.hip, leg.foot);
  const json st = s.edit({{"op", "rotate"}, {"joint", limb.joint}, {"child", limb.child}, {"axis", {1, 0, 0}}, {"angle", 60}});
  const Pose p = parse_pose(json{{"rotations", {{{"joint", limb.joint}, {"child", limb.child}, {"axis", {1, 0, 0}}, {"angle", 60}}}}}, "test");
  const Mask want = reconstruct(apply_pose(rest, p));
  EXPECT_EQ(st["counts"]["posed_voxels"], count_nonzero(want));
  EXPECT_NE(st["counts"]["posed_voxels"], st["counts"]["rest_voxels"]);
  // The posed tree the page draws is apply_pose()'s.
  const json t = s.tree("posed");
  const SkeletonTree posed = apply_pose(rest, p);
  ASSERT_EQ(t["nodes"], posed.nodes.size());
  for (std::size_t i = 0; i < posed.nodes.size(); i += 37) {
    const Vec3 w = posed.grid.index_to_world(posed.nodes[i].position);
    EXPECT_NEAR(t["position"][3 * i].get<double>(), w.x(), 1e-9);
    EXPECT_NEAR(t["position"][3 * i + 2].get<double>(), w.z(), 1e-9);
  }
  // Setting the same limb again replaces its rotation instead of adding one.
  const json st2 = s.edit({{"op", "rotate"}, {"joint", limb.joint}, {"child", limb.child}, {"axis", {1, 0, 0}}, {"angle", 60}});
  EXPECT_EQ(st2["pose"]["rotations"].size(), 1u);
  EXPECT_EQ(st2["counts"]["posed_voxels"], st["counts"]["posed_voxels"]);
}

TEST(EditSession, UndoRedoAndMergedSteps) {
  InsectFile in;
  EditSession s(VolumeSource{in.file.string()}, in.options());
  const json rest = s.state();
  // A slider moving: one step.
  for (double tp : {2.1, 2.2, 2.3}) s.set_skeleton({{"thinness", tp}, {"merge", "slider"}});
  EXPECT_EQ(s.state()["undo"], 1);
  const auto [j, c] = a_limb(s);
  s.edit({{"op", "rotate"}, {"joint", j}, {"child", c}, {"axis", {0, 0, 1}}, {"angle", 10}, {"merge", "drag-1"}});
  s.edit({{"op", "rotate"}, {"joint", j}, {"child", c}, {"axis", {0, 0, 1}}, {"angle", 20}, {"merge", "drag-1"}});
  json st = s.state();
  EXPECT_EQ(st["undo"], 2);
  EXPECT_EQ(st["pose"]["rotations"][0]["angle"], 20);
  st = s.undo();  // the drag
  EXPECT_TRUE(st["pose"]["rotations"].empty());
  EXPECT_EQ(st["params"]["thinness"], 2.3);
  st = s.undo();  // the slider
  EXPECT_EQ(st["params"]["thinness"], 2.0);
  EXPECT_EQ(st["counts"], rest["counts"]);
  EXPECT_THROW(s.undo(), InvalidArgument);
  st = s.redo();
  EXPECT_EQ(st["params"]["thinness"], 2.3);
  EXPECT_EQ(st["redo"], 1);
  // A new edit clears redo.
  st = s.edit({{"op", "scale_radius"}, {"node", 3}, {"factor", 1.2}, {"falloff", 4}});
  EXPECT_EQ(st["redo"], 0);
  EXPECT_THROW(s.redo(), InvalidArgument);
  // Wheel steps on one node compose into one bulge.
  st = s.edit({{"op", "scale_radius"}, {"node", 3}, {"factor", 1.2}, {"falloff", 4}});
  ASSERT_EQ(st["pose"]["edits"].size(), 1u);
  EXPECT_NEAR(st["pose"]["edits"][0]["factor"].get<double>(), 1.44, 1e-12);
  EXPECT_EQ(st["pose"]["edits"][0]["type"], "bulge");
}

TEST(EditSession, BadRequestsLeaveTheStateAsItWas) {
  InsectFile in;
  EditSession s(VolumeSource{in.file.string()}, in.options());
  const json before = s.state();
  EXPECT_THROW(s.edit({{"op", "rotate"}, {"joint", 99999}, {"child", 1}, {"axis", {1, 0, 0}}, {"angle", 5}}), InvalidArgument);
  const auto [j, c] = a_limb(s);
  EXPECT_THROW(s.edit({{"op", "rotate"}, {"joint", j}, {"child", 300}, {"axis", {1, 0, 0}}, {"angle", 5}}), InvalidArgument);
  EXPECT_THROW(s.edit({{"op", "rotate"}, {"joint", j}, {"child", c}, {"axis", {0, 0, 0}}, {"angle", 5}}), InvalidData);
  EXPECT_THROW(s.edit({{"op", "rotate"}, {"joint", j}, {"child", c}, {"axis", {1, 0, 0}}, {"angle", INFINITY}}), InvalidArgument);
  EXPECT_THROW(s.edit({{"op", "scale_radius"}, {"node", 1}, {"factor", -1}}), InvalidArgument);
  EXPECT_THROW(s.edit({{"op", "explode"}}), InvalidArgument);
  EXPECT_THROW(s.edit(json::array()), InvalidArgument);
  EXPECT_THROW(s.set_skeleton({{"thinness", 5.0}}), InvalidArgument);
  EXPECT_THROW(s.set_skeleton({{"thinness", 4.07}}), InvalidData);  // no voxel passes
  EXPECT_THROW(s.keys({{"op", "goto"}, {"time", 3}}), InvalidArgument);
  EXPECT_THROW(s.mesh("sideways"), InvalidArgument);
  EXPECT_THROW(s.tree("sideways"), InvalidArgument);
  json after = s.state();
  EXPECT_EQ(after, before);
}

TEST(EditSession, FilesStayInTheOutputFolder) {
  InsectFile in;
  EditSession s(VolumeSource{in.file.string()}, in.options());
  EXPECT_THROW(s.output_path("../x.json"), InvalidArgument);
  EXPECT_THROW(s.output_path("a/../../x.json"), InvalidArgument);
  EXPECT_THROW(s.output_path("/tmp/x.json"), InvalidArgument);
  EXPECT_THROW(s.output_path(""), InvalidArgument);
  fs::create_symlink("/", in.dir / "root");
  EXPECT_THROW(s.output_path("root/etc/x.json"), InvalidArgument);
  EXPECT_EQ(s.output_path("sub/x.json"), fs::weakly_canonical(in.dir.path()) / "sub/x.json");
  EXPECT_THROW(s.save({{"what", "pose"}, {"file", "../p.json"}}), InvalidArgument);
  EXPECT_THROW(s.save({{"what", "animation"}, {"file", "a.json"}}), InvalidArgument);  // no key yet
  EXPECT_THROW(s.start_export({{"format", "bvh"}, {"file", "missing/x.bvh"}}), IoError);
  EXPECT_THROW(s.start_export({{"format", "bvh"}, {"file", "x.glb"}}), InvalidArgument);
}

TEST(EditSession, KeyframesSaveAnAnimationTheLibraryReads) {
  InsectFile in;
  EditSession s(VolumeSource{in.file.string()}, in.options());
  s.keys({{"op", "set"}, {"time", 0}});
  const auto [j, c] = a_limb(s);
  s.edit({{"op", "rotate"}, {"joint", j}, {"child", c}, {"axis", {0, 0, 1}}, {"angle", 30}});
  s.keys({{"op", "set"}, {"time", 0.5}});
  s.keys({{"op", "fps"}, {"fps", 12}});
  const json st = s.state();
  EXPECT_EQ(st["keys"], json::array({0.0, 0.5}));
  const json r = s.save({{"what", "animation"}, {"file", "walk.json"}});
  const Animation a = read_animation(r["path"].get<std::string>());
  ASSERT_EQ(a.keys.size(), 2u);
  EXPECT_EQ(a.fps, 12);
  const SkeletonTree rest = build_skeleton_tree(skeleton_from_mask(mask_from_source(VolumeSource{in.file.string()}), {}));
  const Rig rig = make_rig(rest, a);
  EXPECT_EQ(bake(a, rig).frames(), 7);
  // The frame at 0.5 s is the keyed pose; goto brings a key's pose back.
  const json t = s.tree("posed", 0.5), posed = s.tree("posed");
  EXPECT_EQ(t["position"], posed["position"]);
  s.edit({{"op", "clear_pose"}});
  EXPECT_EQ(s.keys({{"op", "goto"}, {"time", 0.5}})["pose"]["rotations"].size(), 1u);
  // A saved pose loads back as one undo step.
  s.save({{"what", "pose"}, {"file", "p.json"}});
  s.edit({{"op", "clear_pose"}});
  const json l = s.load({{"what", "pose"}, {"file", "p.json"}});
  EXPECT_EQ(l["pose"]["rotations"].size(), 1u);
  // An export job runs to the end and writes its file.
  const json job = s.start_export({{"format", "bvh"}, {"file", "walk.bvh"}});
  json state;
  for (int i = 0; i < 500; ++i) {
    state = s.job(job["job"]);
    if (state["state"] != "running") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_EQ(state["state"], "done") << state.dump();
  EXPECT_TRUE(fs::exists(in.dir / "walk.bvh"));
  // A video of the 7 frames, through ffmpeg: an MP4 file.
  const json video = s.start_export({{"format", "mp4"}, {"file", "walk.mp4"}});
  for (int i = 0; i < 3000; ++i) {
    state = s.job(video["job"]);
    if (state["state"] != "running") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_EQ(state["state"], "done") << state.dump();
  std::ifstream mp4(in.dir / "walk.mp4", std::ios::binary);
  std::string head(12, '\0');
  mp4.read(head.data(), 12);
  EXPECT_EQ(head.substr(4, 4), "ftyp");
}

TEST(EditSession, TreeInputHasAFixedSkeleton) {
  InsectFile in;
  const SkeletonTree rest = build_skeleton_tree(skeleton_from_mask(mask_from_source(VolumeSource{in.file.string()}), {}));
  write_tree(in.dir / "tree.json", rest);
  EditSession s(VolumeSource{(in.dir / "tree.json").string()}, in.options());
  const json st = s.state();
  EXPECT_EQ(st["kind"], "tree");
  EXPECT_EQ(st["params"]["editable"], false);
  EXPECT_EQ(st["counts"]["posed_voxels"], count_nonzero(reconstruct(rest)));
  EXPECT_THROW(s.set_skeleton({{"thinness", 2.5}}), InvalidArgument);
}

TEST(EditSession, UnusableInputsAreRefused) {
  fixtures::TempDir dir("edit");
  EditOptions o;
  o.out_dir = dir.path();
  EXPECT_THROW(EditSession(VolumeSource{(dir / "none.nrrd").string()}, o), IoError);
  write_volume(dir / "empty.nrrd", AnyGrid(Mask(Geometry{.dims = {8, 8, 8}})));
  EXPECT_THROW(EditSession(VolumeSource{(dir / "empty.nrrd").string()}, o), InvalidData);
  o.out_dir = dir / "missing";
  write_volume(dir / "ball.nrrd", AnyGrid(generate_ellipsoid()));
  EXPECT_THROW(EditSession(VolumeSource{(dir / "ball.nrrd").string()}, o), IoError);
}


// A Mixamo-named walk loaded as the animation: retargeted onto the figure's humanoid template
// rig by name, one key a frame, and the posed tree moves.
TEST(EditSession, ABvhClipOfAnotherSkeletonLoadsRetargetedByName) {
  fixtures::TempDir dir{"edit_clip"};
  const fs::path file = dir / "figure.nrrd";
  write_volume(file, AnyGrid(generate_figure().mask));
  EditOptions o;
  o.out_dir = dir.path();
  o.rig = true;
  EditSession s(VolumeSource{file.string()}, o);
  write_walk_bvh(dir / "walk.bvh", {.frames = 12});
  const json l = s.load({{"what", "animation"}, {"file", "walk.bvh"}});
  ASSERT_TRUE(l.contains("retarget")) << l.dump().substr(0, 400);
  EXPECT_EQ(l["retarget"]["map"], "mixamo");
  EXPECT_EQ(l["retarget"]["mapped"]["mixamorig:LeftUpLeg"], "hip.L");
  EXPECT_EQ(s.keys({{"op", "goto"}, {"time", 0.0}})["keys"].size(), 12u);
  const json rest = s.tree("rest"), posed = s.tree("posed", 3.0 / 24.0);
  EXPECT_NE(rest["position"], posed["position"]);
  // A clip no name matches is refused and changes nothing.
  std::ofstream(dir / "alien.bvh") << "HIERARCHY\nROOT Base\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition "
                                       "Zrotation Xrotation Yrotation\n  End Site\n  {\n    OFFSET 0 5 0\n  }\n}\nMOTION\n"
                                       "Frames: 1\nFrame Time: 0.04\n0 0 0 0 0 0\n";
  EXPECT_THROW(s.load({{"what", "animation"}, {"file", "alien.bvh"}}), InvalidData);
  EXPECT_EQ(s.keys({{"op", "goto"}, {"time", 0.0}})["keys"].size(), 12u);
}
