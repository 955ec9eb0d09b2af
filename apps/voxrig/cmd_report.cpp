#include <iostream>

#include "common.hpp"
#include "voxrig/core/atomic_file.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/showcase/report.hpp"

namespace voxrig::cli {

void register_report(CLI::App& app) {
  struct Opts {
    InputOptions in;
    std::string out;
    ReportOptions rep;
    OutputSwitches sw;
  };
  auto o = std::make_shared<Opts>();
  auto* c = app.add_subcommand("report", "one self-contained HTML page: facts, pictures, quality, timings");
  c->add_option("input", o->in.path, "input volume")->required();
  c->add_option("-o,--output", o->out, "report.html")->required();
  c->add_option("--thinness", o->rep.skeleton.thinness, "TP in chamfer units (default 2)");
  c->add_option("--alpha", o->rep.tree.alpha, "connectivity parameter")->capture_default_str();
  c->add_option("--title", o->rep.title, "page title");
  add_raw_options(c, o->in);
  add_segment_options(c, o->in);
  add_switches(c, o->sw);
  c->callback([o] {
    o->rep.rule = o->in.rule();
    TerminalProgress progress(o->sw.quiet);
    Timings t;
    const AnyGrid v = read_source(o->in.source(), &t);
    const std::string html = t.time("report", [&] { return make_report(v, o->in.path, o->rep, progress); });
    t.time("write", [&] { write_text_file(o->out, html); });
    progress.finish();
    if (o->sw.json)
      print_json({{"command", "report"}, {"output", o->out}, {"bytes", html.size()}, {"timings", t.to_json()}});
  });
}

}  // namespace voxrig::cli
