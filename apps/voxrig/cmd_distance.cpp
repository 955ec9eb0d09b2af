#include <iostream>

#include "common.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/dt/chamfer345.hpp"

namespace voxrig::cli {

void register_distance(CLI::App& app) {
  struct Opts {
    InputOptions in;
    std::string out, method = "two-pass";
    OutputSwitches sw;
  };
  auto o = std::make_shared<Opts>();
  auto* c = app.add_subcommand("distance", "the <3,4,5> distance transform (uint16, chamfer units)");
  c->add_option("input", o->in.path, "input volume")->required();
  c->add_option("-o,--output", o->out, "output volume, same geometry")->required();
  c->add_option("--method", o->method, "two-pass (Borgefors, fast) | peel (the paper's)")
      ->check(CLI::IsMember({"two-pass", "peel"}));
  add_raw_options(c, o->in);
  add_segment_options(c, o->in);
  add_switches(c, o->sw);
  c->callback([o] {
    format_from_path(o->out);
    TerminalProgress progress(o->sw.quiet);
    Timings t;
    const AnyGrid v = t.time("read", [&] { return load_volume(o->in); });
    const Mask m = t.time("segment", [&] { return segment(v, o->in.rule()); });
    const Chamfer345Options opt{.method = o->method == "peel" ? DistanceMethod::peel
                                                               : DistanceMethod::two_pass};
    const DistanceField d = t.time("distance", [&] { return chamfer345(m, opt, progress); });
    progress.finish();
    t.time("write", [&] { write_volume(o->out, AnyGrid(d)); });
    if (o->sw.json) {
      std::uint16_t mx = 0;
      for (auto x : d.values()) mx = std::max(mx, x);
      print_json({{"command", "distance"}, {"input", o->in.path}, {"output", o->out},
                  {"method", o->method}, {"units", "chamfer345"}, {"max_dt", mx},
                  {"grid", geometry_json(d.geometry())}, {"timings", t.to_json()}});
    }
  });
}

}  // namespace voxrig::cli
