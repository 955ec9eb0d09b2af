#include <iostream>

#include "common.hpp"
#include "voxrig/core/text.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/filter/smooth.hpp"

namespace voxrig::cli {

void register_smooth(CLI::App& app) {
  struct Opts {
    InputOptions in;
    std::string out, metric = "chamfer";
    SmoothOptions so;
    bool no_fill = false;
    OutputSwitches sw;
  };
  auto o = std::make_shared<Opts>();
  auto* c = app.add_subcommand("smooth",
                               "remove bumps, spurs and specks by regrowing from a thinner skeleton, and fill "
                               "one-voxel dents and holes (uint8 0/1 on the input's grid)");
  c->add_option("input", o->in.path, "input volume")->required();
  c->add_option("-o,--output", o->out, "output volume")->required();
  c->add_option("--thinness", o->so.skeleton.thinness,
                "strength: TP of the skeleton regrown, in the DT's unit (default 1 chamfer unit, or 1/3 of the "
                "smallest spacing for euclidean); higher removes more");
  c->add_option("--min-radius", o->so.min_radius,
                "balls of this radius or less are dropped, in the DT's unit (default an edge step: 4 chamfer "
                "units, or the shortest face diagonal in mm)");
  c->add_flag("--no-fill", o->no_fill, "only remove: do not fill dents and holes");
  add_metric_option(c, o->metric);
  add_raw_options(c, o->in);
  add_segment_options(c, o->in);
  add_switches(c, o->sw);
  c->callback([o] {
    format_from_path(o->out);
    o->so.skeleton.metric = parse_metric_kind(o->metric);
    o->so.fill = !o->no_fill;
    o->so.validate();
    TerminalProgress progress(o->sw.quiet);
    Timings t;
    const Mask m = mask_from_source(o->in.source(), &t);
    const SmoothResult r = t.time("smooth", [&] { return smooth(m, o->so, progress); });
    progress.finish();
    t.time("write", [&] { write_volume(o->out, AnyGrid(r.mask)); });
    if (o->sw.json) {
      print_json({{"command", "smooth"},
                  {"input", o->in.path},
                  {"output", o->out},
                  {"thinness", r.thinness},
                  {"min_radius", r.min_radius},
                  {"metric", Metric::for_grid(o->so.skeleton.metric, m.geometry()).name()},
                  {"fill", o->so.fill},
                  {"voxels_before", r.voxels_before},
                  {"voxels_after", r.voxels_after},
                  {"added", r.added},
                  {"removed", r.removed},
                  {"components_before", r.components_before},
                  {"components_after", r.components_after},
                  {"timings", t.to_json()}});
    } else if (!o->sw.quiet) {
      std::cerr << counted(std::uint64_t(r.voxels_before), "voxel") << " -> " << r.voxels_after << " (+" << r.added << " -" << r.removed
                << "), components " << r.components_before << " -> " << r.components_after << " -> " << o->out
                << "\n";
    }
  });
}

}  // namespace voxrig::cli
