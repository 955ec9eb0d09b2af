// The editor's server: its request parser (httplib behind voxrig's deadline stream), the Host
// and token checks and the JSON API, over a real socket on 127.0.0.1. One server and session
// live for the whole run. The first input byte picks how the rest is sent: 0-3 as the body of a
// POST to one of the JSON routes, above that as raw request bytes, however malformed. Each request
// must get an answer or a closed connection within the deadlines; a crash, a sanitizer report or
// a hang is a finding. Exports are left out: they start background jobs (videos through ffmpeg).
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <memory>
#include <thread>

#include "fuzz_common.hpp"
#include "voxrig/edit/server.hpp"
#include "voxrig/generate/shapes.hpp"
#include "voxrig/io/volume_io.hpp"

namespace {

struct Editor {
  std::unique_ptr<voxrig::EditSession> session;
  std::unique_ptr<voxrig::EditServer> server;
  std::thread thread;
  Editor() {
    const auto dir = voxrig::fuzz::workdir();
    voxrig::write_volume(dir / "ellipsoid.nrrd", voxrig::AnyGrid(voxrig::generate_ellipsoid()));
    voxrig::EditOptions o;
    o.out_dir = dir;
    session = std::make_unique<voxrig::EditSession>(voxrig::VolumeSource{(dir / "ellipsoid.nrrd").string()}, o);
    server = std::make_unique<voxrig::EditServer>(
        *session, voxrig::ServerOptions{.token = "fuzz", .header_deadline = std::chrono::milliseconds(300),
                                        .request_deadline = std::chrono::milliseconds(500),
                                        .response_deadline = std::chrono::milliseconds(2000), .threads = 4});
    thread = std::thread([this] { server->run(); });
  }
};

Editor& editor() {
  static Editor* e = new Editor;  // never destroyed: the fuzzer exits from anywhere
  return *e;
}

void exchange(int port, const std::string& request) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(std::uint16_t(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0) {
    for (std::size_t sent = 0; sent < request.size();) {  // a signal may cut a send short
      const ssize_t n = ::send(fd, request.data() + sent, request.size() - sent, MSG_NOSIGNAL);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) break;  // the server closed first: what it answers is still read below
      sent += std::size_t(n);
    }
    ::shutdown(fd, SHUT_WR);  // the request ends here: the server need not wait for more
    // libFuzzer's -timeout watchdog is a SIGALRM every second: poll() and recv() then end early
    // with EINTR, which is no answer from the server. Only the deadline's passing is a hang.
    char buf[65536];
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    for (;;) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(until - std::chrono::steady_clock::now()).count();
      pollfd p{fd, POLLIN, 0};
      const int r = left > 0 ? ::poll(&p, 1, int(left)) : 0;
      if (r < 0 && errno == EINTR) continue;
      if (r <= 0) {
        std::fprintf(stderr, "the server neither answered nor closed within 5 s\n");
        std::abort();
      }
      const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) break;
    }
  }
  ::close(fd);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Editor& e = editor();
  if (size == 0) return 0;
  static const char* routes[] = {"/api/edit", "/api/keys", "/api/skeleton", "/api/load"};
  const std::string rest(reinterpret_cast<const char*>(data) + 1, size - 1);
  std::string request;
  if (data[0] < 4) {
    request = std::string("POST ") + routes[data[0]] + "?token=fuzz HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
              "Connection: close\r\nContent-Length: " + std::to_string(rest.size()) + "\r\n\r\n" + rest;
  } else {
    request = rest;
    if (request.find("/api/export") != std::string::npos) return 0;
  }
  exchange(e.server->port(), request);
  return 0;
}
