#include <iostream>

#include "common.hpp"
#include "voxrig/showcase/demo.hpp"

namespace voxrig::cli {

void register_demo(CLI::App& app) {
  struct Opts {
    DemoOptions demo;
    std::string dir = "demo-out";
    OutputSwitches sw;
  };
  auto o = std::make_shared<Opts>();
  auto* c = app.add_subcommand("demo", "the whole pipeline on the built-in insect -> demo-out/");
  c->add_option("-o,--output", o->dir, "output folder")->capture_default_str();
  add_switches(c, o->sw);
  c->callback([o] {
    o->demo.output_dir = o->dir;
    TerminalProgress progress(o->sw.quiet);
    const nlohmann::json j = run_demo(o->demo, progress);
    progress.finish();
    if (o->sw.json) {
      nlohmann::json k = j;
      k.erase("summary");
      print_json(k);
    } else {
      std::cout << j["summary"].get<std::string>() << "  files in " << o->dir << "/\n";
    }
  });
}

}  // namespace voxrig::cli
