#pragma once
// The Blender add-on `voxrig_blender` as an installable zip.
//
// What it computes: a zip that Blender installs (Preferences > Add-ons > Install, or
// bpy.ops.preferences.addon_install(filepath=...)) holding voxrig_blender/ - the add-on's Python
// sources, embedded in the library when it was built - and voxrig_blender/module_dir.py, which
// records the folder of the voxrig Python module the add-on imports.
//
// Choice: the zip records the module's folder instead of bundling the module. The module is a
// native extension linked against voxrig's and Debian's shared libraries (ITK, OpenVDB, TBB),
// which Blender's Python loads from the system like any other process; a copy in the zip would
// still need them. By default the folder is this build's (build/python), so a build tree's add-on
// works with no other step. On another machine: install the module (`cmake --install`, into
// Python's site-packages, where Debian's Blender finds it), or set the folder in the add-on's
// preferences, or pass --module-dir.
//
// The files are stored deflated with fixed times (1980-01-01), so one build writes the same
// bytes every time. Atomic: the zip is complete or absent. Cost: a few ms.
#include <filesystem>
#include <string>
#include <vector>

namespace voxrig {

struct BlenderAddonOptions {
  /// The folder holding the voxrig package (voxrig/__init__.py) that the add-on imports; empty:
  /// record none (the add-on then imports voxrig from Python's path).
  std::filesystem::path module_dir;
};

/// The folder of this build's Python module (build/python), or empty when it is not there.
std::filesystem::path built_python_module_dir();

/// The add-on's file names inside the zip (voxrig_blender/...).
std::vector<std::string> blender_addon_files();

/// Writes the add-on zip to `path`. Throws IoError when it cannot be written, InvalidArgument when
/// module_dir is given but holds no voxrig package.
void write_blender_addon(const std::filesystem::path& path, const BlenderAddonOptions& opt = {});

}  // namespace voxrig
