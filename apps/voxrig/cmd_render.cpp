#include <cmath>
#include <iostream>
#include <numbers>

#include "common.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/regrow/reconstruct.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/render/render.hpp"
#include "voxrig/render/slice.hpp"
#include "voxrig/render/video.hpp"
#include "voxrig/path/network.hpp"
#include "voxrig/tree/tree_io.hpp"

namespace voxrig::cli {

namespace {

struct RenderArgs {
  InputOptions in;
  std::string out, mode = "shaded", size = "512x512", fit = "object", skeleton, centerlines;
  std::vector<double> view, window;
  bool perspective = false, no_nodes = false, no_edges = false;
  std::optional<double> iso;
  int turntable = 0, montage = 0;
  std::string slice, slice_mm, axis = "z";
  double fps = 24;
  RenderOptions ro;
  OutputSwitches sw;
};

// --slice / --slice-mm / --montage: grey sections with the object's outline, no ray casting.
void render_slices(const RenderArgs& o) {
  if (int(!o.slice.empty()) + int(!o.slice_mm.empty()) + int(o.montage > 0) > 1)
    throw InvalidArgument("--slice, --slice-mm and --montage exclude each other");
  if (!o.out.ends_with(".png")) throw InvalidArgument("'" + o.out + "': slices are written as .png images");
  Timings t;
  AnyGrid volume;
  std::optional<Mask> object;
  if (is_tree_file(o.in.path)) {
    const SkeletonTree tree = t.time("read", [&] { return read_tree(o.in.path); });
    object = t.time("regrow", [&] { return reconstruct(tree); });
    volume = AnyGrid(*object);
  } else {
    volume = read_source(o.in.source(), &t);
    // The outline: the object the flags pick, or a mask's own voxels.
    if (o.in.threshold || o.in.label) object = segment(volume, o.in.rule());
    else if (type_of(volume) == VoxelType::u8 && value_range(volume)[1] <= 1) object = segment(volume, {});
  }
  SliceOptions so;
  const auto [w, h] = parse_size(o.size);
  so.width = w, so.height = h;
  if (!o.window.empty()) so.window = std::array<double, 2>{o.window[0], o.window[1]};
  Image img;
  const Mask* outline = object ? &*object : nullptr;
  if (o.montage) {
    so.axis = o.axis[0] - 'x';
    img = t.time("render", [&] { return render_montage(volume, outline, o.montage, so); });
  } else {
    parse_slice(o.slice.empty() ? o.slice_mm : o.slice, !o.slice_mm.empty(), geometry_of(volume), so);
    img = t.time("render", [&] { return render_slice(volume, outline, so); });
  }
  t.time("write", [&] { write_png(o.out, img); });
  if (o.sw.json)
    print_json({{"command", "render"}, {"input", o.in.path}, {"output", o.out}, {"mode", o.montage ? "montage" : "slice"},
                {"axis", std::string(1, char('x' + so.axis))}, {"slice", o.montage ? nlohmann::json(nullptr) : nlohmann::json(so.index)},
                {"size", {w, h}}, {"timings", t.to_json()}});
}

// A ray-cast picture, or a turntable video of --turntable frames.
void render_picture(RenderArgs& o) {
  RenderOptions& ro = o.ro;
  ro.mode = o.mode == "mip" ? RenderMode::mip : o.mode == "dvr" ? RenderMode::dvr : RenderMode::shaded;
  const auto [w, h] = parse_size(o.size);
  ro.width = w, ro.height = h;
  if (!o.view.empty()) ro.azimuth = o.view[0], ro.elevation = o.view[1];
  ro.projection = o.perspective ? Projection::perspective : Projection::orthographic;
  ro.fit = o.fit == "grid" ? Fit::grid : Fit::object;
  if (!o.window.empty()) ro.window = std::array<double, 2>{o.window[0], o.window[1]};
  ro.overlay_nodes = !o.no_nodes;
  ro.overlay_edges = !o.no_edges;
  if (o.turntable < 0 || o.turntable > 3600) throw InvalidArgument("--turntable must be in 1..3600 frames");
  const bool video = o.out.ends_with(".mp4") || o.out.ends_with(".gif");
  if (o.turntable > 0 && !video) throw InvalidArgument("--turntable writes a video: use an .mp4 or .gif output");
  if (o.turntable == 0 && !o.out.ends_with(".png"))
    throw InvalidArgument("'" + o.out + "': render writes .png images (or .mp4/.gif with --turntable)");
  ro.validate();
  if (video) require_ffmpeg();
  TerminalProgress progress(o.sw.quiet);
  Timings t;
  AnyGrid volume;
  SkeletonTree tree, overlay;
  const bool tree_input = is_tree_file(o.in.path);
  if (tree_input) {
    tree = t.time("read", [&] { return read_tree(o.in.path); });
    volume = t.time("regrow", [&] { return AnyGrid(reconstruct(tree, {}, progress)); });
    ro.skeleton = &tree;
  } else {
    volume = read_source(o.in.source(), &t);
    if (o.in.label) volume = segment(volume, o.in.rule());
  }
  if (!o.skeleton.empty()) {
    overlay = read_tree(o.skeleton);
    check_overlay_grid(overlay.grid, geometry_of(volume), o.skeleton, o.in.path);
    ro.skeleton = &overlay;
  }
  std::vector<OverlayCurve> curves;
  if (!o.centerlines.empty()) {
    const SkeletonTree ct = read_tree(o.centerlines);
    check_overlay_grid(ct.grid, geometry_of(volume), o.centerlines, o.in.path);
    curves = network_curves(centerline_network(ct));
    ro.curves = &curves;
  }
  ro.iso = o.iso ? *o.iso : o.in.threshold ? *o.in.threshold : default_iso(volume);
  const VolumeRenderer r = t.time("prepare", [&] { return VolumeRenderer(volume, ro.mode, ro.iso, ro.window); });
  if (o.turntable > 0) {
    const double az0 = ro.azimuth;
    t.time("render", [&] {
      encode_video(o.out, o.turntable, o.fps, [&](int i) {
        RenderOptions f = ro;
        f.azimuth = az0 + 360.0 * i / o.turntable;
        return r.render(f);
      }, progress);
    });
  } else {
    const Image img = t.time("render", [&] { return r.render(ro, progress); });
    t.time("write", [&] { write_png(o.out, img); });
  }
  progress.finish();
  if (o.sw.json)
    print_json({{"command", "render"}, {"input", o.in.path}, {"output", o.out}, {"mode", o.mode},
                {"size", {ro.width, ro.height}}, {"frames", std::max(1, o.turntable)},
                {"timings", t.to_json()}});
}

}  // namespace

void register_render(CLI::App& app) {
  auto o = std::make_shared<RenderArgs>();
  auto* c = app.add_subcommand("render", "ray-cast a volume or a skeleton tree to a PNG, MP4 or GIF, or draw grey slices of it (--slice, --montage)");
  c->add_option("input", o->in.path, "volume, or TREE.json (its regrowth with the tree overlaid)")->required();
  c->add_option("-o,--output", o->out, "out.png, or spin.mp4 / spin.gif with --turntable")->required();
  c->add_option("--mode", o->mode, "shaded (iso-surface) | mip | dvr (emission-absorption)")
      ->check(CLI::IsMember({"shaded", "mip", "dvr"}));
  c->add_option("--view", o->view, "AZIMUTH,ELEVATION in degrees (default 35,25; +z is up)")
      ->delimiter(',')
      ->expected(2);
  c->add_option("--size", o->size, "WIDTHxHEIGHT in pixels (default 512x512)");
  c->add_flag("--perspective", o->perspective, "perspective camera (default orthographic)");
  c->add_option("--fov", o->ro.fov, "perspective field of view, degrees (default 30)");
  c->add_option("--scale", o->ro.scale, "orthographic pixels per mm (default: fit the view)");
  c->add_option("--fit", o->fit, "frame the object (default) or the whole grid")
      ->check(CLI::IsMember({"object", "grid"}));
  c->add_option("--iso", o->iso, "shaded: iso-value (default 0.5 for 0..1 data, else the mid-range)");
  c->add_option("--window", o->window, "mip/dvr: LO,HI value range (default: data min,max)")
      ->delimiter(',')
      ->expected(2);
  c->add_option("--opacity", o->ro.opacity, "dvr: opacity scale (default 1)");
  c->add_option("--surface-opacity", o->ro.surface_opacity,
                "shaded: surface opacity in [0,1] (default 1, 0.35 with a skeleton or centreline overlay)");
  c->add_option("--skeleton", o->skeleton, "overlay this TREE.json: nodes by radius, edges, joints");
  c->add_option("--centerlines", o->centerlines, "overlay the centreline network of this TREE.json, coloured by radius");
  c->add_flag("--no-nodes", o->no_nodes, "overlay without node spheres");
  c->add_flag("--no-edges", o->no_edges, "overlay without tree edges");
  c->add_option("--turntable", o->turntable, "render N frames around the object into an .mp4/.gif");
  c->add_option("--fps", o->fps, "frames per second of videos (default 24)");
  c->add_option("--slice", o->slice, "AXIS=INDEX (x=, y= or z=): a windowed grey slice with the object's outline");
  c->add_option("--slice-mm", o->slice_mm, "AXIS=MM: the slice nearest that world coordinate (mm)");
  c->add_option("--montage", o->montage, "N evenly spaced slices along --axis in a grid");
  c->add_option("--axis", o->axis, "the montage's axis (default z)")->check(CLI::IsMember({"x", "y", "z"}));
  add_raw_options(c, o->in);
  add_segment_options(c, o->in);
  add_switches(c, o->sw);
  c->callback([o] {
    if (!o->slice.empty() || !o->slice_mm.empty() || o->montage) return render_slices(*o);
    render_picture(*o);
  });
}

}  // namespace voxrig::cli
