#include "voxrig/render/video.hpp"

#include <fcntl.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "voxrig/core/atomic_file.hpp"
#include "voxrig/core/error.hpp"

extern char** environ;

namespace fs = std::filesystem;

namespace voxrig {

fs::path find_ffmpeg() {
  if (const char* e = std::getenv("VOXRIG_FFMPEG"); e && *e) {
    std::error_code ec;
    return fs::exists(e, ec) ? fs::path(e) : fs::path();
  }
  const char* path = std::getenv("PATH");
  std::stringstream ss(path ? path : "/usr/bin:/bin");
  std::string dir;
  while (std::getline(ss, dir, ':')) {
    const fs::path p = fs::path(dir.empty() ? "." : dir) / "ffmpeg";
    if (::access(p.c_str(), X_OK) == 0) return p;
  }
  return {};
}

void require_ffmpeg() {
  if (find_ffmpeg().empty()) throw IoError(std::string(kFfmpegMissing));
}

void encode_video(const fs::path& path, int frames, double fps, const std::function<Image(int)>& frame,
                  Progress& progress) {
  std::string ext = path.extension().string();
  for (auto& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  if (ext != ".mp4" && ext != ".gif")
    throw InvalidArgument("'" + path.string() + "': a video must end in .mp4 or .gif");
  if (frames < 1) throw InvalidArgument("a video needs at least one frame");
  if (!(fps > 0 && fps <= 240)) throw InvalidArgument("frame rate must be in (0, 240]");
  require_ffmpeg();
  const fs::path ffmpeg = find_ffmpeg();
  AtomicOutput out(path);
  const Image first = frame(0);
  const int W = first.width, H = first.height;
  const std::string size = std::to_string(W) + "x" + std::to_string(H);
  const std::string rate = std::to_string(fps);
  const fs::path log = out.staging() / "ffmpeg.log";
  std::vector<std::string> args = {ffmpeg.string(), "-hide_banner", "-loglevel", "error", "-y",
                                   "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", size, "-r", rate,
                                   "-i", "-"};
  if (ext == ".mp4") {
    // yuv420p needs even sizes: pad by one pixel where needed.
    args.insert(args.end(), {"-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-c:v", "libx264", "-preset",
                             "medium", "-crf", "18", "-pix_fmt", "yuv420p", "-movflags", "+faststart"});
  } else {
    args.insert(args.end(), {"-vf", "split[a][b];[a]palettegen=stats_mode=diff[p];[b][p]paletteuse=dither=bayer",
                             "-loop", "0"});
  }
  args.push_back(out.path().string());
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);

  // A stream socket, not a pipe: send(MSG_NOSIGNAL) reports a dying encoder as EPIPE without
  // raising SIGPIPE, so no process-wide signal disposition is touched (other threads of the
  // host program keep theirs).
  int pipefd[2];
  if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, pipefd) != 0) throw IoError("cannot start ffmpeg: no socket pair");
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, pipefd[0], 0);
  posix_spawn_file_actions_addclose(&fa, pipefd[1]);
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 2, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid;
  const int rc = posix_spawn(&pid, ffmpeg.c_str(), &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  ::close(pipefd[0]);
  if (rc != 0) {
    ::close(pipefd[1]);
    throw IoError("cannot start ffmpeg (" + ffmpeg.string() + ")");
  }
  bool write_failed = false;
  std::string error;
  try {
    for (int i = 0; i < frames && !write_failed; ++i) {
      progress.check();
      const Image img = i == 0 ? first : frame(i);
      if (img.width != W || img.height != H) throw InvalidArgument("video frames differ in size");
      const std::uint8_t* p = img.rgb.data();
      std::size_t left = img.rgb.size();
      while (left > 0) {
        const ssize_t n = ::send(pipefd[1], p, left, MSG_NOSIGNAL);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) {
          write_failed = true;
          break;
        }
        p += n, left -= std::size_t(n);
      }
      progress.update("video", double(i + 1) / frames);
    }
  } catch (...) {
    ::close(pipefd[1]);
    int st;
    ::waitpid(pid, &st, 0);
    throw;
  }
  ::close(pipefd[1]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  if (write_failed || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    std::ifstream f(log);
    std::string line;
    std::getline(f, line);
    throw IoError("ffmpeg failed to write '" + path.string() + "'" + (line.empty() ? "" : ": " + line));
  }
  std::error_code ec;
  fs::remove(log, ec);
  out.commit();
}

}  // namespace voxrig
