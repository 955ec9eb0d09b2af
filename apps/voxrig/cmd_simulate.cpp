#include <iostream>

#include "common.hpp"
#include "voxrig/core/text.hpp"
#include "voxrig/core/atomic_file.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/physics/simulate.hpp"
#include "voxrig/tree/tree_io.hpp"

namespace voxrig::cli {

void register_simulate(CLI::App& app) {
  struct Opts {
    std::string tree, out;
    SimulateOptions so;
    std::vector<double> gravity;
    OutputSwitches sw;
  };
  auto o = std::make_shared<Opts>();
  auto* c = app.add_subcommand("simulate",
                               "limbs under gravity on the tree's joints (point masses from the regrown volume, rigid "
                               "bones, springs to the rest shape) -> an animation that voxrig animate regrows");
  c->add_option("tree", o->tree, "skeleton-tree file (.json)")->required();
  c->add_option("-o,--output", o->out, "animation file (.json, voxrig-animation)")->required();
  c->add_option("--frames", o->so.frames, "frames, the first at rest")->capture_default_str();
  c->add_option("--fps", o->so.fps, "frames per second")->capture_default_str();
  c->add_option("--gravity", o->gravity, "X,Y,Z in mm/s^2, world axes (default 0,0,-9810)")->delimiter(',')->expected(3);
  c->add_option("--stiffness", o->so.stiffness, "K in 1/s^2: springs that hold the rest shape (0: limp)")
      ->capture_default_str();
  c->add_option("--damping", o->so.damping, "D in 1/s (0: no loss)")->capture_default_str();
  c->add_option("--pin", o->so.pins, "joint that does not move (name or node id; repeatable; default the trunk: the root and every joint at least half as thick)");
  c->add_option("--ground", o->so.ground,
                "a ground plane the balls cannot pass, in mm along -gravity (default for rigs: the rest object's lowest point)");
  c->add_flag("!--no-collisions", o->so.collide, "rigs: no ground, limb-limb contacts or cone limits");
  add_switches(c, o->sw);
  c->callback([o] {
    if (!is_tree_file(o->out)) throw InvalidArgument("the output of simulate is an animation .json: '" + o->out + "'");
    if (!o->gravity.empty()) o->so.gravity = Vec3(o->gravity[0], o->gravity[1], o->gravity[2]);
    o->so.validate();
    check_not_input(o->out);
    TerminalProgress progress(o->sw.quiet);
    Timings t;
    const SkeletonTree tree = t.time("read", [&] { return read_tree(o->tree); });
    const Simulation sim = t.time("simulate", [&] { return simulate(tree, o->so, progress); });
    progress.finish();
    t.time("write", [&] { write_text_file(o->out, animation_to_json(sim).dump(1) + "\n"); });
    if (o->sw.json) {
      double total = 0;
      for (double m : sim.mass) total += m;
      nlohmann::json pins = nlohmann::json::array();
      for (std::size_t j = 0; j < sim.pinned.size(); ++j)
        if (sim.pinned[j]) pins.push_back(sim.armature.joints[j].name);
      print_json({{"command", "simulate"},
                  {"input", o->tree},
                  {"output", o->out},
                  {"frames", o->so.frames},
                  {"fps", o->so.fps},
                  {"joints", sim.armature.joints.size()},
                  {"pinned", pins},
                  {"mass_g", total},
                  {"substeps", sim.substeps},
                  {"collisions", sim.collisions},
                  {"contacts", sim.contacts},
                  {"energy_first", sim.energy.front()},
                  {"energy_max", *std::max_element(sim.energy.begin(), sim.energy.end())},
                  {"energy_last", sim.energy.back()},
                  {"timings", t.to_json()}});
    } else if (!o->sw.quiet) {
      std::cerr << counted(sim.armature.joints.size(), "joint") << ", " << counted(std::uint64_t(o->so.frames), "frame") << " -> "
                << o->out << "\n";
    }
  });
}

}  // namespace voxrig::cli
