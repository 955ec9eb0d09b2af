#include <cstdio>
#include <iostream>

#include "common.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/interchange/gltf.hpp"
#include "voxrig/path/centerline_formats.hpp"
#include "voxrig/path/centerline.hpp"
#include "voxrig/path/path_io.hpp"
#include "voxrig/render/flythrough.hpp"
#include "voxrig/tree/tree_io.hpp"

namespace voxrig::cli {

namespace {

Vec3 parse_point(const std::string& s, const char* flag) {
  double v[3];
  char tail;
  if (std::sscanf(s.c_str(), "%lf,%lf,%lf%c", &v[0], &v[1], &v[2], &tail) != 3 || !std::isfinite(v[0]) ||
      !std::isfinite(v[1]) || !std::isfinite(v[2]))
    throw InvalidArgument(std::string(flag) + " wants three numbers X,Y,Z, not '" + s + "'");
  return {v[0], v[1], v[2]};
}

}  // namespace

void register_path(CLI::App& app) {
  struct Opts {
    std::string tree, out, from, to, video, camera, size = "512x512";
    bool world = false;
    PathOptions path;
    double fov = 70, fps = 25;
    OutputSwitches sw;
  };
  auto o = std::make_shared<Opts>();
  auto* c = app.add_subcommand("path", "the centreline between two points along the skeleton tree, with camera frames; "
                                       "optionally a fly-through video");
  c->add_option("tree", o->tree, "skeleton-tree file (.json)")->required();
  c->add_option("-o,--output", o->out, "path file (.json)")->required();
  c->add_option("--from", o->from, "start point X,Y,Z (index space; mm with --world); default: an end of the tree's longest path");
  c->add_option("--to", o->to, "end point X,Y,Z; default: the other end of the longest path");
  c->add_flag("--world", o->world, "--from and --to are world coordinates in mm");
  add_path_options(c, o->path);
  c->add_option("--fly-through", o->video, "also render a fly-through video along the path (.mp4 or .gif), one frame a sample");
  c->add_option("--camera", o->camera, "also write the camera flight as a glTF 2.0 binary (.glb) for Blender");
  c->add_option("--size", o->size, "fly-through frame size WIDTHxHEIGHT")->capture_default_str();
  c->add_option("--fov", o->fov, "fly-through field of view, degrees (vertical)")->capture_default_str();
  c->add_option("--fps", o->fps, "fly-through frame rate")->capture_default_str();
  add_switches(c, o->sw);
  c->callback([o] {
    o->path.validate();
    if (!o->out.ends_with(".json")) throw InvalidArgument("'" + o->out + "': the path file is JSON (.json)");
    if (o->from.empty() != o->to.empty()) throw InvalidArgument("give both --from and --to, or neither");
    if (!o->video.empty() && !o->video.ends_with(".mp4") && !o->video.ends_with(".gif"))
      throw InvalidArgument("'" + o->video + "': the fly-through is a .mp4 or .gif video");
    if (!o->camera.empty() && !o->camera.ends_with(".glb")) throw InvalidArgument("'" + o->camera + "': the camera flight is a .glb file");
    FlyThroughOptions fo;
    std::tie(fo.width, fo.height) = parse_size(o->size);
    fo.fov = o->fov, fo.fps = o->fps;
    fo.validate();
    Timings t;
    TerminalProgress progress(o->sw.quiet);
    const SkeletonTree tree = t.time("read", [&] { return read_tree(o->tree); });
    if (tree.nodes.size() < 2) throw InvalidData("'" + o->tree + "': the tree has fewer than two nodes: no path");
    int a, b;
    {
      const BallSet balls(tree);
      if (o->from.empty()) {
        const auto ends = longest_path_ends(tree);
        a = ends[0], b = ends[1];
      } else {
        Vec3 p = parse_point(o->from, "--from"), q = parse_point(o->to, "--to");
        if (p == q) throw InvalidArgument("--from and --to are the same point");
        if (o->world) p = tree.grid.world_to_index(p), q = tree.grid.world_to_index(q);
        a = node_at(tree, balls, p, o->world);
        b = node_at(tree, balls, q, o->world);
      }
    }
    const Centerline line = t.time("centerline", [&] { return path_between(tree, a, b, o->path); });
    t.time("write", [&] { write_path(o->out, line, o->path.step); });
    if (!o->camera.empty()) t.time("camera", [&] { write_camera_gltf(o->camera, line, fo.fov, double(fo.width) / fo.height, fo.fps); });
    if (!o->video.empty()) t.time("fly_through", [&] { write_fly_through(o->video, tree, line, fo, progress); });
    progress.finish();
    if (o->sw.json) {
      // The path file's summary fields, without its samples and node list.
      nlohmann::json j = path_to_json(line, o->path.step);
      j.erase("samples"), j.erase("nodes"), j.erase("format"), j.erase("version");
      j.update({{"command", "path"}, {"tree", o->tree}, {"output", o->out}, {"samples", line.samples.size()},
                {"timings", t.to_json()}});
      if (!o->video.empty()) j["fly_through"] = {{"output", o->video}, {"frames", line.samples.size()}, {"width", fo.width}, {"height", fo.height}};
      if (!o->camera.empty()) j["camera"] = o->camera;
      print_json(j);
      return;
    }
    if (o->sw.quiet) return;
    std::printf("path %d -> %d: %zu samples every %g mm, length %.1f mm (chord %.1f mm, tortuosity %.3f)\n", a, b,
                line.samples.size(), o->path.step, line.length_mm, line.chord_mm, line.tortuosity());
    std::printf("  radius mean %.2f mm, min %.2f mm, max %.2f mm; largest turn of the up vector %.2f deg\n",
                line.mean_radius_mm, line.min_radius_mm, line.max_radius_mm, line.max_turn_deg);
    std::printf("  wrote %s%s%s%s%s\n", o->out.c_str(), o->video.empty() ? "" : ", ", o->video.c_str(),
                o->camera.empty() ? "" : ", ", o->camera.c_str());
  });
}

}  // namespace voxrig::cli
