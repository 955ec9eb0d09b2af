#include <iostream>
#include <utility>

#include "common.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/dt/chamfer345.hpp"
#include "voxrig/dt/euclidean.hpp"

namespace voxrig::cli {

void register_distance(CLI::App& app) {
  struct Opts {
    InputOptions in;
    std::string out, method = "two-pass", metric = "chamfer";
    OutputSwitches sw;
  };
  auto o = std::make_shared<Opts>();
  auto* c = app.add_subcommand("distance",
                               "distance transform: chamfer (uint16, chamfer units) or euclidean (float32, mm)");
  c->add_option("input", o->in.path, "input volume")->required();
  c->add_option("-o,--output", o->out, "output volume, same geometry")->required();
  c->add_option("--method", o->method, "two-pass (Borgefors, fast) | peel (the paper's)")
      ->check(CLI::IsMember({"two-pass", "peel"}));
  add_metric_option(c, o->metric);
  add_raw_options(c, o->in);
  add_segment_options(c, o->in);
  add_switches(c, o->sw);
  c->callback([o] {
    format_from_path(o->out);
    TerminalProgress progress(o->sw.quiet);
    Timings t;
    AnyGrid v = read_source(o->in.source(), &t);
    // The mask alone is needed from here: the volume becomes it (or is freed once it is made).
    const Mask m = t.time("segment", [&] { return segment(std::move(v), o->in.rule()); });
    const Metric metric = Metric::for_grid(parse_metric_kind(o->metric), m.geometry());
    nlohmann::json j{{"command", "distance"}, {"input", o->in.path}, {"output", o->out},
                     {"metric", metric.name()}, {"dt_unit", metric.dt_unit()}, {"dt_unit_mm", metric.unit_mm(m.geometry())}};
    if (metric.kind == MetricKind::euclidean) {
      Grid<float> d = t.time("distance", [&] { return euclidean_distance(m, progress); });
      progress.finish();
      float mx = 0;
      for (auto x : d.values()) mx = std::max(mx, x);
      j["units"] = "mm";
      j["max_dt"] = mx;
      j["grid"] = geometry_json(d.geometry());
      t.time("write", [&] { write_volume(o->out, AnyGrid(std::move(d))); });  // moved: no copy of the field
    } else {
      const Chamfer345Options opt{.method = o->method == "peel" ? DistanceMethod::peel : DistanceMethod::two_pass};
      DistanceField d = t.time("distance", [&] { return chamfer_field(m, metric.weights, opt, progress).to_grid(); });
      progress.finish();
      std::uint16_t mx = 0;
      for (auto x : d.values()) mx = std::max(mx, x);
      j["method"] = o->method;
      j["units"] = metric.name();
      j["max_dt"] = mx;
      j["grid"] = geometry_json(d.geometry());
      t.time("write", [&] { write_volume(o->out, AnyGrid(std::move(d))); });
    }
    if (o->sw.json) {
      j["timings"] = t.to_json();
      print_json(j);
    }
  });
}

}  // namespace voxrig::cli
