#include <iostream>

#include "common.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/showcase/figure.hpp"

namespace voxrig::cli {

void register_figure(CLI::App& app) {
  struct Opts {
    std::string kind;
    InputOptions in;
    std::string out;
    std::vector<double> view;
    FigureOptions fig;
    OutputSwitches sw;
  };
  auto o = std::make_shared<Opts>();
  auto* c = app.add_subcommand("figure", "labelled panels like the paper's Fig. 1 (thinness) and Fig. 2 (alpha)");
  c->add_option("kind", o->kind, "thinness | alpha")->required()->check(CLI::IsMember({"thinness", "alpha"}));
  c->add_option("input", o->in.path, "input volume")->required();
  c->add_option("-o,--output", o->out, "fig.png")->required();
  c->add_option("--values", o->fig.values, "comma-separated TP or alpha values (default 2.0,2.6,2.85 / 0.5,0.75,0.95)")
      ->delimiter(',');
  c->add_option("--thinness", o->fig.skeleton.thinness, "TP for alpha sheets (default 2)");
  c->add_option("--alpha", o->fig.tree.alpha, "alpha for thinness sheets")->capture_default_str();
  c->add_option("--panel", o->fig.panel, "panel edge in pixels")->capture_default_str();
  c->add_option("--view", o->view, "AZIMUTH,ELEVATION in degrees")->delimiter(',')->expected(2);
  add_raw_options(c, o->in);
  add_segment_options(c, o->in);
  add_switches(c, o->sw);
  c->callback([o] {
    o->fig.kind = o->kind == "alpha" ? FigureKind::alpha : FigureKind::thinness;
    if (o->fig.values.empty())
      o->fig.values = o->fig.kind == FigureKind::alpha ? std::vector<double>{0.5, 0.75, 0.95}
                                                       : std::vector<double>{2.0, 2.6, 2.85};
    if (!o->view.empty()) o->fig.azimuth = o->view[0], o->fig.elevation = o->view[1];
    o->fig.rule = o->in.rule();
    o->fig.validate();
    if (!o->out.ends_with(".png"))
      throw InvalidArgument("'" + o->out + "': figures are written as .png");
    TerminalProgress progress(o->sw.quiet);
    Timings t;
    const AnyGrid v = read_source(o->in.source(), &t);
    const Image img = t.time("figure", [&] { return make_figure(v, o->fig, progress); });
    t.time("write", [&] { write_png(o->out, img); });
    progress.finish();
    if (o->sw.json)
      print_json({{"command", "figure"}, {"kind", o->kind}, {"output", o->out}, {"values", o->fig.values},
                  {"size", {img.width, img.height}}, {"timings", t.to_json()}});
  });
}

}  // namespace voxrig::cli
