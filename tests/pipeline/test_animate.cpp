// The one path from an animation to frames and video: every frame file is regrow_frame()'s
// volume, which is the posed tree regrown; a rerun replaces the older frames; the pictures are
// the ray-cast frames through one camera that frames every pose; videos need ffmpeg before any
// work, with the one message.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/io/volume_io.hpp"
#include "voxrig/pipeline/animate.hpp"
#include "voxrig/pose/animation.hpp"
#include "voxrig/regrow/reconstruct.hpp"
#include "voxrig/render/render.hpp"
#include "voxrig/render/video.hpp"

using namespace voxrig;
namespace fs = std::filesystem;

namespace {

// A chain swinging its far half 90 degrees about z over `frames` frames at 4 fps.
struct Swing {
  SkeletonTree rest = fixtures::chain(21);
  Rig rig;
  Clip clip;
  explicit Swing(int frames = 5) {
    const nlohmann::json doc = {
        {"format", "voxrig-animation"},
        {"fps", 4},
        {"keyframes",
         {{{"time", 0}, {"pose", nlohmann::json::object()}},
          {{"time", (frames - 1) / 4.0}, {"pose", {{"rotations", {{{"joint", 10}, {"axis", {0, 0, 1}}, {"angle", 90}}}}}}}}}};
    const Animation a = parse_animation(doc, "swing.json", ".");
    rig = make_rig(rest, a);
    clip = bake(a, rig);
  }
};

std::size_t frame_files(const fs::path& dir, const std::string& ext) {
  std::size_t n = 0;
  for (const auto& e : fs::directory_iterator(dir)) n += e.path().filename().string().ends_with(ext);
  return n;
}

}  // namespace

TEST(Animate, EveryFrameFileIsThePosedTreeRegrown) {
  const Swing s;
  ASSERT_EQ(s.clip.frames(), 5);
  const fixtures::TempDir d("animate");
  AnimateOptions opt;
  opt.format = "nrrd";
  const AnimateResult r = animate_to_files(s.rig, s.clip, d / "frames", opt);
  EXPECT_EQ(r.frames, 5);
  EXPECT_EQ(frame_files(d / "frames", ".nrrd"), 5u);
  for (int f = 0; f < 5; ++f) {
    char name[32];
    std::snprintf(name, sizeof name, "frame_%04d.nrrd", f + 1);
    const Mask want = reconstruct(frame_tree(s.rig, s.clip, f));
    const RegrownFrame frame = regrow_frame(s.rig, s.clip, f, opt);
    EXPECT_EQ(std::get<Mask>(frame.volume).values(), want.values()) << f;
    EXPECT_EQ(&frame.mask(), &std::get<Mask>(frame.volume));  // a mask frame is its own object
    EXPECT_EQ(std::get<Mask>(read_volume(d / "frames" / name)).values(), want.values()) << f;
  }
  // The swing moves the far half: the last frame differs from the first.
  EXPECT_NE(std::get<Mask>(regrow_frame(s.rig, s.clip, 0, opt).volume).values(),
            std::get<Mask>(regrow_frame(s.rig, s.clip, 4, opt).volume).values());
  EXPECT_GT(r.timings.get("regrow"), 0.0);
  EXPECT_THROW((void)regrow_frame(s.rig, s.clip, 5, opt), InvalidArgument);
}

TEST(Animate, ARerunReplacesTheOlderFramesOfItsFormatOnly) {
  const fixtures::TempDir d("animate_rerun");
  AnimateOptions opt;
  opt.format = "nrrd";
  animate_to_files(Swing(5).rig, Swing(5).clip, d / "f", opt);
  opt.format = "vdb";
  animate_to_files(Swing(2).rig, Swing(2).clip, d / "f", opt);
  opt.format = "nrrd";
  const Swing three(3);
  animate_to_files(three.rig, three.clip, d / "f", opt);
  EXPECT_EQ(frame_files(d / "f", ".nrrd"), 3u);  // frames 4 and 5 of the first run are gone
  EXPECT_EQ(frame_files(d / "f", ".vdb"), 2u);   // another format's frames stay
  opt.format = "png";
  EXPECT_THROW(animate_to_files(three.rig, three.clip, d / "f", opt), InvalidArgument);
  EXPECT_EQ(frame_files(d / "f", ".nrrd"), 3u);
}

TEST(Animate, PicturesAreTheRayCastFramesThroughOneCameraFramingEveryPose) {
  const Swing s;
  AnimateOptions opt;
  opt.render.width = 64, opt.render.height = 48;
  const RenderOptions camera = animation_camera(s.rig, s.clip, opt);
  ASSERT_TRUE(camera.frame_box.has_value());
  for (int f = 0; f < s.clip.frames(); ++f)
    for (const TreeNode& n : frame_tree(s.rig, s.clip, f).nodes)
      for (int a = 0; a < 3; ++a) {
        EXPECT_LE((*camera.frame_box)[0][a], n.position[a] + 1e-9);
        EXPECT_GE((*camera.frame_box)[1][a], n.position[a] - 1e-9);
      }
  const RegrownFrame frame = regrow_frame(s.rig, s.clip, 2, opt);
  EXPECT_EQ(frame_picture(frame, opt, camera).rgb, render(frame.volume, camera).rgb);
  opt.render.fit = Fit::grid;
  EXPECT_FALSE(animation_camera(s.rig, s.clip, opt).frame_box.has_value());
}

TEST(Animate, VideosNeedFfmpegBeforeAnyWorkWithTheOneMessage) {
  const Swing s;
  const fixtures::TempDir d("animate_video");
  AnimateOptions opt;
  opt.video = d / "v.mp4";
  ::setenv("VOXRIG_FFMPEG", "/nonexistent/ffmpeg", 1);
  for (int call = 0; call < 2; ++call) {
    try {
      if (call == 0) animate_to_files(s.rig, s.clip, d / "frames", opt);
      else animate_to_video(s.rig, s.clip, opt);
      ADD_FAILURE() << "no ffmpeg, no error";
    } catch (const IoError& e) {
      EXPECT_EQ(std::string(e.what()), std::string(kFfmpegMissing));
    }
  }
  ::unsetenv("VOXRIG_FFMPEG");
  EXPECT_FALSE(fs::exists(d / "frames"));
  EXPECT_FALSE(fs::exists(d / "v.mp4"));
  ASSERT_FALSE(find_ffmpeg().empty()) << "ffmpeg is a dependency: scripts/setup.sh installs it";
  opt.render.width = 64, opt.render.height = 48;
  const AnimateResult r = animate_to_video(s.rig, s.clip, opt);
  EXPECT_EQ(r.frames, 5);
  EXPECT_GT(fs::file_size(d / "v.mp4"), 100u);
  EXPECT_THROW(animate_to_video(s.rig, s.clip, AnimateOptions{}), InvalidArgument);  // no video named
}

TEST(Animate, GreyFramesKeepTheRestValuesAndReturnTheirObjectWhenAsked) {
  const Swing s;
  Grid<std::int16_t> rest(s.rest.grid, 0);
  const Mask object = reconstruct(s.rest);
  for (std::size_t i = 0; i < rest.size(); ++i) rest.values()[i] = object.values()[i] ? std::int16_t(100 + i % 7) : 0;
  const AnyGrid grey(rest);
  AnimateOptions opt;
  opt.values = ValueMapping::inverse;
  opt.rest = &grey;
  const RegrownFrame at_rest = regrow_frame(s.rig, s.clip, 0, opt, true);
  ASSERT_TRUE(std::holds_alternative<Grid<std::int16_t>>(at_rest.volume));
  EXPECT_EQ(std::get<Grid<std::int16_t>>(at_rest.volume).values(), rest.values());  // frame 0 is the rest pose
  EXPECT_EQ(at_rest.mask().values(), object.values());
  EXPECT_EQ(regrow_frame(s.rig, s.clip, 0, opt, false).object.size(), 0u);
}
