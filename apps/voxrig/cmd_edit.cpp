#include <fcntl.h>
#include <spawn.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <iostream>
#include <thread>

#include "common.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/edit/server.hpp"
#include "voxrig/edit/session.hpp"
#include "voxrig/rig/template.hpp"

extern char** environ;

namespace voxrig::cli {

namespace {

// Opens the URL in the desktop's browser, when there is a desktop and xdg-open; quietly does
// nothing otherwise (the URL is on stdout).
void open_browser(const std::string& url) {
  if (!std::getenv("DISPLAY") && !std::getenv("WAYLAND_DISPLAY")) return;
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
  std::string prog = "xdg-open";
  char* argv[] = {prog.data(), const_cast<char*>(url.c_str()), nullptr};
  pid_t pid = 0;
  posix_spawnp(&pid, "xdg-open", &fa, nullptr, argv, environ);
  posix_spawn_file_actions_destroy(&fa);
}

}  // namespace

void register_edit(CLI::App& app) {
  struct Opts {
    InputOptions in;
    std::string metric = "chamfer", out = ".", templ = "auto";
    int port = 0;
    bool no_browser = false;
    EditOptions eo;
    OutputSwitches sw;
  };
  auto o = std::make_shared<Opts>();
  auto* c = app.add_subcommand("edit", "the interactive editor in the browser: skeleton sliders, limbs, keyframes");
  c->add_option("input", o->in.path, "volume (any reader) or TREE.json")->required();
  c->add_option("--port", o->port, "port on 127.0.0.1 (default: a free one)")->check(CLI::Range(0, 65535));
  c->add_flag("--no-browser", o->no_browser, "only print the URL; do not open a browser");
  c->add_option("--out", o->out, "folder that saves and exports are written into (default: the current one)");
  c->add_option("--thinness", o->eo.skeleton.thinness, "first skeleton: TP in the DT's unit (default: the metric's)");
  c->add_option("--alpha", o->eo.tree.alpha, "first tree: connectivity")->capture_default_str();
  c->add_flag("--lossless", o->eo.skeleton.lossless, "first skeleton: lossless");
  add_metric_option(c, o->metric);
  c->add_option("--tolerance", o->eo.pose.tolerance, "armature bend tolerance, mm")->capture_default_str();
  c->add_flag("--blend", o->eo.pose.blend, "blended joints (no cracks, no pile-up)");
  o->eo.rig = true;
  c->add_flag("!--no-rig", o->eo.rig, "start on the plain skeleton tree instead of its rig (voxrig rig)");
  c->add_option("--significance", o->eo.rig_options.significance, "the rig's first significance")->capture_default_str();
  c->add_option("--bones", o->eo.rig_options.bones, "the rig's first bone budget")->capture_default_str();
  c->add_option("--template", o->templ, "the rig's template: humanoid, quadruped, auto (the better fit, else the "
                "geometric rig) or none")->capture_default_str();
  add_raw_options(c, o->in);
  add_segment_options(c, o->in);
  add_switches(c, o->sw, false);
  c->callback([o] {
    o->eo.skeleton.metric = parse_metric_kind(o->metric);
    o->eo.rig_options.templ = parse_rig_template(o->templ);
    o->eo.out_dir = o->out;
    disable_hard_stop();  // Ctrl-C closes the port and lets running exports finish or stop
    if (!edit_page_available())
      throw InvalidArgument("this voxrig was built without the editor's page: run scripts/setup.sh (it installs "
                            "the page's npm packages), then build again");
    TerminalProgress progress(o->sw.quiet);
    EditSession session(o->in.source(), o->eo, progress);
    progress.finish();
    EditServer server(session, {.port = o->port});
    std::cout << server.url() << std::endl;
    if (!o->sw.quiet) std::cerr << "voxrig edit: serving " << o->in.path << " (Ctrl-C stops)\n";
    if (!o->no_browser) open_browser(server.url());
    std::thread serve([&] { server.run(); });
    while (!stop_requested()) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    server.stop();
    serve.join();
    if (!o->sw.quiet) std::cerr << "voxrig edit: stopped\n";
  });
}

}  // namespace voxrig::cli
