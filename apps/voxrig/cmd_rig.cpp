#include <iostream>

#include "common.hpp"
#include "voxrig/core/text.hpp"
#include "voxrig/pipeline/skeletonize.hpp"
#include "voxrig/rig/rig.hpp"
#include "voxrig/rig/template.hpp"
#include "voxrig/tree/tree_io.hpp"

namespace voxrig::cli {

void register_rig(CLI::App& app) {
  struct Opts {
    InputOptions in;
    std::string out, metric = "chamfer";
    SkeletonOptions skel;
    TreeOptions tree;
    RigOptions rig;
    bool rigid = false;
    std::string templ = "auto", detail = "body", frame = "auto", denoise = "auto";
    LabelFlags labels;
    OutputSwitches sw;
  };
  auto o = std::make_shared<Opts>();
  auto* c = app.add_subcommand("rig", "the armature an animator would draw: a few joints, bridged regrowth -> RIG.json");
  c->add_option("input", o->in.path, "input volume, or a skeleton-tree file (.json)")->required();
  c->add_option("-o,--output", o->out, "rig file (.json): a tree file that carries the rig; a folder with --all-labels")
      ->required();
  c->add_option("--bones", o->rig.bones, "keep the N most significant bones (N >= 1)")->capture_default_str();
  c->add_option("--significance", o->rig.significance,
                "prune leaf branches that reach less than this many of their radii beyond their parent's ball")
      ->capture_default_str();
  c->add_option("--bend", o->rig.bend, "bend tolerance, in radii of the limb (Douglas-Peucker)")->capture_default_str();
  c->add_option("--bend-angle", o->rig.bend_angle, "degrees a bend turns at least")->capture_default_str();
  c->add_option("--template", o->templ,
                "humanoid, quadruped, auto (the better fit, else the geometric rig) or none (the geometric rig)")
      ->capture_default_str();
  c->add_option("--frame", o->frame,
                "which side is a template's .L: lps (+x, the patient's left), fit (up x front of the fitted body) or "
                "auto (lps for DICOM and NIfTI input, whose world is the patient's LPS frame; fit otherwise)")
      ->capture_default_str();
  c->add_option("--detail", o->detail,
                "body: the template's joints; hands: a humanoid's fingers too, where the hands show them "
                "(thumb.L.1 ... pinky.R.tip, on top of --bones)")
      ->capture_default_str();
  c->add_flag("--rigid", o->rigid, "poses turn bones rigidly (no blending near joints)");
  c->add_option("--fill-cavities", o->rig.fill_cavities,
                "fill the object's enclosed holes of at most N voxels first (a noisy scan's); 0 keeps them")
      ->capture_default_str();
  c->add_option("--denoise", o->denoise,
                "rig the object's 3x3x3 majority vote: auto (where the skeleton says the surface is noisy, as a "
                "thresholded scan's), on or off")
      ->capture_default_str();
  c->add_option("--thinness", o->skel.thinness, "TP in the DT's unit (as voxrig skeleton)");
  c->add_option("--alpha", o->tree.alpha, "connectivity, [0, 1]")->capture_default_str();
  c->add_flag("--lossless", o->skel.lossless, "add the centres of maximal balls: regrowth equals the object");
  add_metric_option(c, o->metric);
  add_raw_options(c, o->in);
  add_segment_options(c, o->in);
  add_label_flags(c, o->labels, o->in);
  add_switches(c, o->sw);
  c->callback([o] {
    o->rig.blend = !o->rigid;
    o->rig.templ = parse_rig_template(o->templ);
    o->rig.denoise = parse_denoise(o->denoise);
    if (o->frame != "auto" && o->frame != "fit" && o->frame != "lps")
      throw InvalidArgument("--frame must be auto, fit or lps, not '" + o->frame + "'");
    if (o->frame == "auto") {
      std::string f;
      try {
        f = source_format(o->in.path, o->in.read_options());
      } catch (const Error&) {
        // a tree file, or an input the reader will refuse in its own words
      }
      o->rig.patient_frame = f == "dicom" || f == "nifti" || f == "nifti-gz";
    } else {
      o->rig.patient_frame = o->frame == "lps";
    }
    if (o->detail != "body" && o->detail != "hands") throw InvalidArgument("--detail must be body or hands, not '" + o->detail + "'");
    o->rig.hands = o->detail == "hands";
    o->skel.metric = parse_metric_kind(o->metric);
    o->rig.validate();
    if (o->labels.on()) {
      LabelMapOptions lo;
      lo.skeleton = o->skel;
      lo.tree = o->tree;
      lo.rig = o->rig;
      return run_label_folder("rig", o->in, o->out, o->labels, lo, o->sw);
    }
    if (!o->out.ends_with(".json")) throw InvalidArgument("'" + o->out + "': a rig is written as a tree file (.json)");
    TerminalProgress progress(o->sw.quiet);
    Timings t;
    RigStats st;
    const SkeletonTree rig = rig_from_source(o->in.source(), o->skel, o->tree, o->rig, progress, &t, &st);
    progress.finish();
    t.time("write", [&] { write_tree(o->out, rig); });
    if (o->sw.json) {
      print_json({{"command", "rig"},
                  {"input", o->in.path},
                  {"output", o->out},
                  {"nodes", rig.nodes.size()},
                  {"joints", st.joints},
                  {"bones", st.bones},
                  {"bridges", st.bridges},
                  {"cuts", st.cuts},
                  {"pruned_branches", st.pruned_branches},
                  {"significance", o->rig.significance},
                  {"template", st.templ},
                  {"template_note", st.template_note.empty() ? nlohmann::json(nullptr) : nlohmann::json(st.template_note)},
                  {"fit_cost", st.fit_cost},
                  {"cavities_filled", st.cavities_filled},
                  {"denoised", st.denoised},
                  {"denoise_votes", st.votes},
                  {"surface_noise", {{"one_voxel_share", st.one_voxel_share},
                                     {"one_voxel_per_100_faces", st.one_voxel_per_100_faces}}},
                  {"frame", st.templ == "none" ? nlohmann::json(nullptr)
                                                : nlohmann::json{{"source", st.frame_source},
                                                                 {"up", {st.up.x(), st.up.y(), st.up.z()}},
                                                                 {"front", {st.front.x(), st.front.y(), st.front.z()}},
                                                                 {"left", {st.left.x(), st.left.y(), st.left.z()}}}},
                  {"timings", t.to_json()}});
    } else if (!o->sw.quiet) {
      if (st.denoised) std::cerr << "rig: the surface is noisy; its 3x3x3 majority vote is rigged (--denoise off rigs the object as it is)\n";
      if (!st.template_note.empty()) std::cerr << "rig: " << st.template_note << "; the geometric rig is used\n";
      else if (st.templ != "none") std::cerr << "rig: the " << st.templ << " template fits\n";
      std::cerr << counted(std::uint64_t(st.joints), "joint") << ", " << counted(std::uint64_t(st.bones), "bone") << ", "
                << counted(std::uint64_t(st.bridges), "bridging ball") << ", "
                << counted(std::uint64_t(st.pruned_branches), "branch", "branches") << " pruned -> " << o->out << "\n";
    }
  });
}

}  // namespace voxrig::cli
