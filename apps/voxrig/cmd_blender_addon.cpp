#include <iostream>

#include "common.hpp"
#include "voxrig/interchange/blender_addon.hpp"

namespace voxrig::cli {

void register_blender_addon(CLI::App& app) {
  struct Opts {
    std::string out, module_dir;
    bool no_module_dir = false;
    OutputSwitches sw;
  };
  auto o = std::make_shared<Opts>();
  auto* c = app.add_subcommand("blender-addon",
                               "write the Blender add-on voxrig_blender as a zip (Blender: Preferences > Add-ons > Install)");
  c->add_option("-o,--output", o->out, "the zip to write (voxrig_blender.zip)")->required();
  c->add_option("--module-dir", o->module_dir,
                "the folder holding the voxrig Python package that the add-on imports (default: this build's "
                "build/python)");
  c->add_flag("--no-module-dir", o->no_module_dir,
              "record no folder: the add-on imports voxrig from Python's path (a module installed by cmake --install)");
  add_switches(c, o->sw);
  c->callback([o] {
    if (o->no_module_dir && !o->module_dir.empty()) throw InvalidArgument("--module-dir and --no-module-dir exclude each other");
    BlenderAddonOptions opt;
    if (!o->module_dir.empty()) opt.module_dir = o->module_dir;
    else if (!o->no_module_dir) opt.module_dir = built_python_module_dir();
    write_blender_addon(o->out, opt);
    const std::string recorded = opt.module_dir.empty() ? "" : std::filesystem::absolute(opt.module_dir).lexically_normal().string();
    if (o->sw.json) {
      print_json({{"command", "blender-addon"}, {"output", o->out}, {"files", blender_addon_files()},
                  {"module_dir", recorded.empty() ? nlohmann::json(nullptr) : nlohmann::json(recorded)}});
    } else if (!o->sw.quiet) {
      std::cerr << "voxrig_blender -> " << o->out << " (voxrig module: "
                << (recorded.empty() ? "from Python's path" : recorded) << ")\n";
    }
  });
}

}  // namespace voxrig::cli
