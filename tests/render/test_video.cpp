// Videos through ffmpeg: the one missing-ffmpeg message, MP4 and GIF encoded and atomic, the
// process's SIGPIPE handling left alone.
#include <gtest/gtest.h>

#include <atomic>
#include <csignal>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/render/image.hpp"
#include "voxrig/render/video.hpp"

using namespace voxrig;
namespace fs = std::filesystem;

TEST(Video, MissingFfmpegSaysWhichPackage) {
  ::setenv("VOXRIG_FFMPEG", "/nonexistent/ffmpeg", 1);
  try {
    encode_video("/tmp/x.mp4", 2, 24, [](int) { return Image(16, 16); });
    FAIL();
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("apt-get install ffmpeg"), std::string::npos);
  }
  ::unsetenv("VOXRIG_FFMPEG");
  EXPECT_THROW(encode_video("/tmp/x.avi", 2, 24, [](int) { return Image(16, 16); }), InvalidArgument);
}

TEST(Video, EncodesMp4AndGif) {
  ASSERT_FALSE(find_ffmpeg().empty()) << "ffmpeg is a dependency: scripts/setup.sh installs it";
  const fixtures::TempDir d("video");
  for (const char* name : {"a.mp4", "a.gif"}) {
    encode_video(d / name, 5, 10, [](int i) { return Image(33, 21, {i * 0.2f, 0.5f, 0.2f}); });
    EXPECT_GT(fs::file_size(d / name), 100u) << name;
  }
  EXPECT_EQ(std::distance(fs::directory_iterator(d), fs::directory_iterator()), 2);
}

TEST(Video, EncodingLeavesTheProcessSigpipeHandlerAlone) {
  // encode_video set SIGPIPE to SIG_IGN for the whole process while it ran: another thread of the
  // host program saw its own handler replaced. Here the encoder dies at once (a stand-in that
  // reads nothing), so every frame written meets a closed socket.
  const fixtures::TempDir dir("sigpipe");
  const fs::path fake = dir / "ffmpeg";
  std::ofstream(fake) << "#!/bin/sh\nexec 0<&-\nsleep 0.3\nexit 1\n";
  fs::permissions(fake, fs::perms::owner_all);
  ::setenv("VOXRIG_FFMPEG", fake.c_str(), 1);
  struct sigaction mine {}, old {};
  mine.sa_handler = count_sigpipe;
  sigaction(SIGPIPE, &mine, &old);
  std::atomic<bool> done{false}, replaced{false};
  std::thread watch([&] {
    while (!done) {
      struct sigaction now {};
      sigaction(SIGPIPE, nullptr, &now);
      if (now.sa_handler != count_sigpipe) replaced = true;
    }
  });
  Image img(640, 480);
  EXPECT_THROW(encode_video(dir / "out.mp4", 50, 24, [&](int) { return img; }), IoError);
  done = true;
  watch.join();
  ::unsetenv("VOXRIG_FFMPEG");
  sigaction(SIGPIPE, &old, nullptr);
  EXPECT_FALSE(replaced.load());
  EXPECT_EQ(g_sigpipe_seen.load(), 0);  // and no SIGPIPE was raised at all
  EXPECT_FALSE(fs::exists(dir / "out.mp4"));
}
