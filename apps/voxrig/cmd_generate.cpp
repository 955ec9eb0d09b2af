#include <iostream>

#include "common.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/generate/neurites.hpp"
#include "voxrig/generate/shapes.hpp"
#include "voxrig/showcase/walk.hpp"

namespace voxrig::cli {

void register_generate(CLI::App& app) {
  struct Opts {
    std::string name, out;
    int size = 128, frames = 48;
    std::optional<int> cells;
    double speed = 0;
    std::uint32_t seed = 1;
    OutputSwitches sw;
  };
  auto o = std::make_shared<Opts>();
  auto* c = app.add_subcommand("generate", "write a built-in synthetic volume (masks: uint8 0/1)");
  c->add_option("name", o->name,
                "insect | ellipsoid | trachea | figure (masks) | phantom (grey float32, 256^3) | labels (a dense uint16 "
                "label map: --cells cells grown from seeded random seeds in --size^3) | neurites (a uint32 label map like a "
                "connectomics cutout: --cells cells of branching, touching tubes with spines in --size^3) | walk (a Mixamo-named walk cycle, .bvh)")
      ->required()
      ->check(CLI::IsMember({"insect", "ellipsoid", "trachea", "figure", "phantom", "labels", "neurites", "walk"}));
  c->add_option("--frames", o->frames, "walk: frames (24 a second)")->capture_default_str();
  c->add_option("--speed", o->speed, "walk: forward root motion, cm/s (0: in place)")->capture_default_str();
  c->add_option("--size", o->size, "labels, neurites: voxels a side")->capture_default_str();
  c->add_option("--cells", o->cells, "labels: number of labels (default 200); neurites: cells (default size^2 / 104, as dense as an EM cutout)");
  c->add_option("--seed", o->seed, "labels, neurites: random seed")->capture_default_str();
  c->add_option("-o,--output", o->out, "output volume (.nrrd .nhdr .mha .mhd .nii .nii.gz .vdb .raw)")
      ->required();
  add_switches(c, o->sw);
  c->callback([o] {
    if (o->name == "walk") {
      if (!o->out.ends_with(".bvh")) throw InvalidArgument("'" + o->out + "': the walk is written as BVH (.bvh)");
      write_walk_bvh(o->out, {.frames = o->frames, .speed = o->speed});
      if (o->sw.json) print_json({{"command", "generate"}, {"name", "walk"}, {"output", o->out}, {"frames", o->frames}});
      else if (!o->sw.quiet) std::cerr << "walk: " << o->frames << " frames -> " << o->out << "\n";
      return;
    }
    format_from_path(o->out);  // fail on a bad extension before the work
    Timings t;
    const AnyGrid v = t.time("generate", [&] {
      if (o->name == "labels") return AnyGrid(generate_labels(o->size, o->cells.value_or(200), o->seed));
      if (o->name == "neurites") {
        const double n = o->size;
        const int cells = o->cells.value_or(std::max(1, int(std::lround(n * n / 104))));
        return AnyGrid(generate_neurites({.size = o->size, .cells = cells, .seed = o->seed}));
      }
      return o->name == "phantom" ? AnyGrid(generate_phantom()) : AnyGrid(generate(o->name));
    });
    t.time("write", [&] { write_volume(o->out, v); });
    const Mask m = segment(v);
    const std::size_t n = count_nonzero(m);
    if (o->sw.json) {
      print_json({{"command", "generate"}, {"name", o->name}, {"output", o->out},
                  {"grid", geometry_json(m.geometry())}, {"object_voxels", n},
                  {"timings", t.to_json()}});
    } else if (!o->sw.quiet) {
      std::cerr << o->name << ": " << m.nx() << "x" << m.ny() << "x" << m.nz() << ", " << n
                << " object voxels -> " << o->out << "\n";
    }
  });
}

}  // namespace voxrig::cli
