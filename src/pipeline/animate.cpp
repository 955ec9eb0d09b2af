#include "voxrig/pipeline/animate.hpp"

#include <cstdio>
#include <system_error>

#include "voxrig/core/atomic_file.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/core/timings.hpp"
#include "voxrig/interchange/bvh.hpp"
#include "voxrig/io/volume_io.hpp"
#include "voxrig/regrow/reconstruct.hpp"
#include "voxrig/render/video.hpp"

namespace fs = std::filesystem;

namespace voxrig {

ImportedClip load_clip(const fs::path& anim, const SkeletonTree& rest, double tolerance, double fps) {
  std::string ext = anim.extension().string();
  for (auto& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  if (ext == ".bvh") return read_bvh(anim, rest);
  if (ext == ".glb" || ext == ".gltf") return read_gltf(anim, rest, fps);
  if (ext == ".json") {
    const Animation a = read_animation(anim);
    ImportedClip c;
    c.rig = make_rig(rest, a, tolerance);
    c.clip = bake(a, c.rig);
    return c;
  }
  throw InvalidArgument("'" + anim.string() + "': an animation is a .json, .bvh, .glb or .gltf file");
}

namespace {
// True when every joint is named as voxrig names a plain tree's joints: root, root_<id>,
// branch_<id>, end_<id>, bend_<id>.
bool node_coded_names(const std::vector<std::string>& names) {
  for (const std::string& n : names) {
    if (n == "root") continue;
    const auto us = n.rfind('_');
    if (us == std::string::npos || us + 1 >= n.size()) return false;
    const std::string pre = n.substr(0, us), id = n.substr(us + 1);
    if ((pre != "root" && pre != "branch" && pre != "end" && pre != "bend") ||
        id.find_first_not_of("0123456789") != std::string::npos)
      return false;
  }
  return true;
}
}  // namespace

ImportedClip load_clip(const fs::path& anim, const SkeletonTree& rest, double tolerance, double fps,
                       const std::optional<JointMap>& map, ClipSource* how) {
  std::string ext = anim.extension().string();
  for (auto& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  const bool bvh = ext == ".bvh", gltf = ext == ".glb" || ext == ".gltf";
  if (!bvh && !gltf) {
    if (map) throw InvalidArgument("--map retargets a BVH or glTF clip: '" + anim.string() + "' is neither");
    return load_clip(anim, rest, tolerance, fps);
  }
  // A clip written for this armature reads exactly; any other is retargeted by name. A clip
  // voxrig wrote for another plain tree names its joints by node ids there ("end_40"): nothing
  // carries over by name, and the exact reader's error stands.
  std::optional<InvalidData> exact;
  if (!map) {
    try {
      return bvh ? read_bvh(anim, rest) : read_gltf(anim, rest, fps);
    } catch (const InvalidData& e) {
      const std::string what = e.what();
      if (what.find("made for a different armature") == std::string::npos &&
          what.find("is not a voxrig joint name") == std::string::npos)
        throw;
      if (what.find("is not a voxrig joint name") == std::string::npos) exact = e;
    }
  }
  const SourceClip src = bvh ? read_bvh_clip(anim) : read_gltf_clip(anim, fps);
  if (exact && node_coded_names(src.names)) throw *exact;
  Retargeted r = retarget(src, rest, RetargetOptions{map});
  if (how) {
    how->retargeted = true;
    how->map = r.map;
    how->mapped = r.mapped;
    how->skipped = r.skipped;
    how->root_scale = r.root_scale;
  }
  ImportedClip c;
  c.rig = std::move(r.rig);
  c.clip = std::move(r.clip);
  return c;
}

void AnimateOptions::validate() const {
  if (format != "vdb" && format != "nrrd" && format != "nii")
    throw InvalidArgument("frame format '" + format + "' (use vdb, nrrd or nii)");
  render.validate();
  if (values && !rest) throw InvalidArgument("grey-value frames need the rest volume");
  if (slice) slice->validate();
  if (montage < 0 || (montage > 0 && !slice)) throw InvalidArgument("a montage needs its slice options");
}

std::string frame_extension(const std::string& format) {
  if (format != "vdb" && format != "nrrd" && format != "nii")
    throw InvalidArgument("frame format '" + format + "' (use vdb, nrrd or nii)");
  return format == "nii" ? ".nii.gz" : "." + format;
}

void write_frame_files(const fs::path& dir, const std::string& ext, int frames,
                       const std::function<void(int, const fs::path&)>& write, const std::function<void()>& before_commit,
                       Progress& progress) {
  std::error_code ec;
  check_not_input(dir);
  const bool created = !fs::exists(dir, ec);
  fs::create_directories(dir, ec);
  if (!fs::is_directory(dir, ec)) throw IoError("cannot create output folder '" + dir.string() + "'");
  // Stage every frame, then move them in: all frames or none.
  remove_stale_staging(dir);
  const fs::path staging = dir / (".voxrig-frames-" + std::to_string(::getpid()));
  fs::create_directories(staging, ec);
  if (ec) throw IoError("cannot write into '" + dir.string() + "': " + ec.message());
  register_staging(staging);
  struct Cleanup {
    fs::path p, dir;
    bool created;
    bool ok = false;
    ~Cleanup() {
      std::error_code e;
      fs::remove_all(p, e);
      unregister_staging(p);
      if (!ok && created) fs::remove(dir, e);
    }
  } cleanup{staging, dir, created};
  for (int f = 0; f < frames; ++f) {
    progress.check();
    char name[32];
    std::snprintf(name, sizeof name, "frame_%04d", f + 1);
    write(f, staging / (std::string(name) + ext));
  }
  if (before_commit) before_commit();
  const CommitSection section;  // an interrupt now waits until the frames are all in place
  if (stop_requested()) throw Cancelled();  // ... or, come before, keeps the earlier frames
  // Replace older frames of this extension, then move the new ones in.
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string n = e.path().filename().string();
    if (n.rfind("frame_", 0) == 0 && n.size() > ext.size() && n.compare(n.size() - ext.size(), ext.size(), ext) == 0)
      fs::remove(e.path(), ec);
  }
  for (const auto& e : fs::directory_iterator(staging, ec)) {
    fs::rename(e.path(), dir / e.path().filename(), ec);
    if (ec) throw IoError("cannot move frames into '" + dir.string() + "': " + ec.message());
  }
  cleanup.ok = true;
}

const Mask& RegrownFrame::mask() const { return object.size() == 0 ? std::get<Mask>(volume) : object; }

RegrownFrame regrow_frame(const Rig& rig, const Clip& clip, int f, const AnimateOptions& opt, bool with_object,
                          Progress& progress, Timings* timings) {
  const SkeletonTree t = timed(timings, "pose", [&] { return frame_tree(rig, clip, f, opt.pose); });
  const RegrowOptions ro{.fill_stretched_edges = opt.pose.blend};
  RegrownFrame out;
  if (opt.values) {
    const GreyOptions go{.mapping = *opt.values, .background = opt.background, .labels = opt.labels, .regrow = ro};
    out.volume = timed(timings, "values", [&] {
      return regrow_values(t, *opt.rest, go, progress, with_object ? &out.object : nullptr);
    });
  } else {
    out.volume = timed(timings, "regrow", [&] { return AnyGrid(reconstruct(t, ro, progress)); });
  }
  return out;
}

RenderOptions animation_camera(const Rig& rig, const Clip& clip, const AnimateOptions& opt) {
  RenderOptions camera = opt.render;
  if (opt.slice || opt.montage > 0) return camera;
  if (camera.fit == Fit::object && !camera.frame_box) {
    const Geometry& g = rig.tree.grid;
    Vec3 lo = Vec3::Constant(1e300), hi = Vec3::Constant(-1e300);
    const double unit = rig.tree.metric.unit_mm(g);
    const double mm_per_voxel = std::min({g.spacing[0], g.spacing[1], g.spacing[2]});
    for (int f = 0; f < clip.frames(); ++f) {
      const SkeletonTree t = frame_tree(rig, clip, f, opt.pose);
      for (const TreeNode& n : t.nodes) {
        const double r = std::isfinite(n.dt) ? n.dt * unit / mm_per_voxel : 0.0;
        lo = lo.cwiseMin(n.position - Vec3::Constant(r));
        hi = hi.cwiseMax(n.position + Vec3::Constant(r));
      }
    }
    const Vec3 top(g.dims[0] - 1, g.dims[1] - 1, g.dims[2] - 1);
    if (lo.x() <= hi.x()) camera.frame_box = std::array<Vec3, 2>{lo.cwiseMax(Vec3::Zero()), hi.cwiseMin(top)};
  }
  if (opt.values && !camera.window) {
    // From the background (what surrounds the posed object) up, so that it stays clear.
    const auto r = value_range(*opt.rest);
    const double lo = std::max(r[0], opt.background);
    if (r[1] > lo) camera.window = std::array<double, 2>{lo, r[1]};
  }
  return camera;
}

Image frame_picture(const RegrownFrame& frame, const AnimateOptions& opt, const RenderOptions& camera, Progress& progress) {
  // Grey frames are drawn from the grey values they hold (not the mask's surface).
  if (opt.montage > 0) return render_montage(frame.volume, &frame.mask(), opt.montage, *opt.slice);
  if (opt.slice) return render_slice(frame.volume, &frame.mask(), *opt.slice);
  return render(frame.volume, camera, progress);
}

AnimateResult animate_to_files(const Rig& rig, const Clip& clip, const fs::path& dir, const AnimateOptions& opt,
                               Progress& progress) {
  opt.validate();
  if (clip.frames() < 1) throw InvalidData("the animation has no frames");
  const bool video = !opt.video.empty();
  if (video) require_ffmpeg();
  AnimateResult res;
  const std::string ext = frame_extension(opt.format);
  std::vector<Image> pictures;  // for the video: drawn as we go, so volumes are not kept
  const RenderOptions camera = video ? animation_camera(rig, clip, opt) : opt.render;
  auto write = [&](int f, const fs::path& file) {
    const RegrownFrame frame = regrow_frame(rig, clip, f, opt, video, null_progress(), &res.timings);
    res.timings.time("write", [&] { write_volume(file, frame.volume); });
    if (video) res.timings.time("render", [&] { pictures.push_back(frame_picture(frame, opt, camera)); });
    progress.update("animate", double(f + 1) / clip.frames());
  };
  auto encode = [&] {
    if (!video) return;
    res.timings.time("video", [&] {
      encode_video(opt.video, clip.frames(), clip.fps, [&](int i) { return pictures[std::size_t(i)]; }, progress);
    });
  };
  write_frame_files(dir, ext, clip.frames(), write, encode, progress);
  res.frames = clip.frames();
  return res;
}

AnimateResult animate_to_video(const Rig& rig, const Clip& clip, const AnimateOptions& opt, Progress& progress) {
  opt.validate();
  if (clip.frames() < 1) throw InvalidData("the animation has no frames");
  if (opt.video.empty()) throw InvalidArgument("animate_to_video needs the video's path");
  require_ffmpeg();
  AnimateResult res;
  const RenderOptions camera = animation_camera(rig, clip, opt);
  res.timings.time("video", [&] {
    encode_video(opt.video, clip.frames(), clip.fps, [&](int f) {
      const RegrownFrame frame = regrow_frame(rig, clip, f, opt, true, null_progress(), &res.timings);
      progress.update("render", double(f) / clip.frames());
      return res.timings.time("render", [&] { return frame_picture(frame, opt, camera); });
    }, progress);
  });
  res.frames = clip.frames();
  return res;
}

}  // namespace voxrig
