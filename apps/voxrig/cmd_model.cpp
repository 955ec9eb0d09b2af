#include <iostream>
#include <utility>

#include "common.hpp"
#include "voxrig/core/text.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/model/model.hpp"

namespace voxrig::cli {

void register_model(CLI::App& app) {
  struct Opts {
    std::string in, out;
    OutputSwitches sw;
  };
  auto o = std::make_shared<Opts>();
  auto* c = app.add_subcommand("model",
                               "a volume (uint8 0/1) from a hand-written skeleton: nodes with positions and radii, "
                               "edges with radii interpolated along them");
  c->add_option("skeleton", o->in, "model file (.json, format voxrig-model)")->required();
  c->add_option("-o,--output", o->out, "output volume")->required();
  add_switches(c, o->sw);
  c->callback([o] {
    format_from_path(o->out);
    TerminalProgress progress(o->sw.quiet);
    Timings t;
    const ModelSkeleton m = t.time("read", [&] { return read_model(o->in); });
    Mask v = t.time("model", [&] { return model_volume(m, progress); });
    progress.finish();
    const std::size_t n = count_nonzero(v);
    const std::size_t components = o->sw.json ? count_components(v) : 0;
    const Geometry grid = v.geometry();
    t.time("write", [&] { write_volume(o->out, AnyGrid(std::move(v))); });  // moved: v is empty from here
    if (o->sw.json) {
      print_json({{"command", "model"},
                  {"input", o->in},
                  {"output", o->out},
                  {"nodes", m.nodes.size()},
                  {"edges", m.edges.size()},
                  {"units", m.in_mm ? "mm" : "voxels"},
                  {"object_voxels", n},
                  {"components", components},
                  {"grid", geometry_json(grid)},
                  {"timings", t.to_json()}});
    } else if (!o->sw.quiet) {
      std::cerr << counted(m.nodes.size(), "node") << ", " << counted(m.edges.size(), "edge") << " -> " << counted(n, "voxel")
                << " -> " << o->out << "\n";
    }
  });
}

}  // namespace voxrig::cli
