// The editor's HTTP server through a real client on 127.0.0.1: the token, errors as JSON,
// confinement of files, concurrent edits and a clean stop.
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>
#include <thread>

#include "testing.hpp"
#include "voxrig/edit/server.hpp"
#include "voxrig/generate/shapes.hpp"
#include "voxrig/io/volume_io.hpp"
// Last: <httplib.h> brings <resolv.h>, whose macro _res breaks Eigen headers included after it.
#include <httplib.h>

using namespace voxrig;
using json = nlohmann::json;
namespace fs = std::filesystem;

namespace {

struct Running {
  fixtures::TempDir dir{"server"};
  std::unique_ptr<EditSession> session;
  std::unique_ptr<EditServer> server;
  std::thread thread;
  explicit Running(ServerOptions so = {.token = "secret-token"}) {
    write_volume(dir / "insect.nrrd", AnyGrid(generate_insect().mask));
    EditOptions o;
    o.out_dir = dir.path();
    session = std::make_unique<EditSession>(VolumeSource{(dir / "insect.nrrd").string()}, o);
    server = std::make_unique<EditServer>(*session, so);
    thread = std::thread([this] { server->run(); });
  }
  ~Running() {
    server->stop();
    thread.join();
  }
  httplib::Client client() const {
    httplib::Client c("127.0.0.1", server->port());
    c.set_read_timeout(30, 0);
    return c;
  }
  std::string q(const std::string& path) const { return path + (path.find('?') == std::string::npos ? "?" : "&") + "token=secret-token"; }
  json post(const std::string& path, const std::string& body, int want = 200) const {
    auto c = client();
    auto r = c.Post(q(path), body, "application/json");
    EXPECT_TRUE(r) << path;
    if (!r) return {};
    EXPECT_EQ(r->status, want) << path << ": " << r->body;
    EXPECT_EQ(r->get_header_value("Content-Type"), "application/json");
    return json::parse(r->body);
  }
};

// A raw TCP client, for what httplib's client will not send.
struct Raw {
  int fd = -1;
  explicit Raw(int port) {
    fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(std::uint16_t(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) ::close(fd), fd = -1;
  }
  ~Raw() {
    if (fd >= 0) ::close(fd);
  }
  bool send(const std::string& s) const { return ::send(fd, s.data(), s.size(), MSG_NOSIGNAL) == ssize_t(s.size()); }
  // Everything until the server closes, or `ms` pass.
  std::string read_all(int ms) const {
    std::string out;
    const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(ms);
    for (;;) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(until - std::chrono::steady_clock::now()).count();
      if (left <= 0) break;
      pollfd p{fd, POLLIN, 0};
      if (::poll(&p, 1, int(left)) <= 0) break;
      char buf[4096];
      const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
      if (n <= 0) break;
      out.append(buf, std::size_t(n));
    }
    return out;
  }
  // True when the server closed the connection (recv sees the end) within `ms`.
  bool closed_within(int ms) const {
    const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(ms);
    for (;;) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(until - std::chrono::steady_clock::now()).count();
      if (left <= 0) return false;
      pollfd p{fd, POLLIN, 0};
      if (::poll(&p, 1, int(left)) <= 0) return false;
      char buf[4096];
      const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
      if (n <= 0) return true;
    }
  }
};

}  // namespace

TEST(EditServer, UrlHasTheTokenAndA127Address) {
  Running r;
  EXPECT_EQ(r.server->url(), "http://127.0.0.1:" + std::to_string(r.server->port()) + "/?token=secret-token");
  EXPECT_GT(r.server->port(), 0);
  // A token made up by the server is 256 bits as 64 hex digits, different each time.
  fixtures::TempDir d("server2");
  EditServer a(*r.session), b(*r.session);
  EXPECT_EQ(a.token().size(), 64u);
  EXPECT_NE(a.token(), b.token());
}

TEST(EditServer, RequestsWithoutTheTokenGet403) {
  Running r;
  auto c = r.client();
  for (const char* path : {"/", "/app.js", "/api/state", "/api/mesh?which=posed", "/api/state?token=wrong",
                           "/api/state?token=secret-tokeN", "/api/state?token="}) {
    auto res = c.Get(path);
    ASSERT_TRUE(res) << path;
    EXPECT_EQ(res->status, 403) << path;
    EXPECT_TRUE(json::parse(res->body).contains("error"));
  }
  auto res = c.Post("/api/edit", R"({"op":"clear_pose"})", "application/json");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 403);
  // The header works as well as the query.
  res = c.Get("/api/state", {{"X-Voxrig-Token", "secret-token"}});
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200);
  EXPECT_EQ(json::parse(res->body)["kind"], "volume");
}

TEST(EditServer, MalformedJsonGets400WithAMessage) {
  Running r;
  for (const char* body : {"{bad", "[1,2", R"({"op":"rotate","joint":1,"child":2,"axis":[1,0,0],"angle":1e999})", "\xff\xfe"}) {
    const json j = r.post("/api/edit", body, 400);
    ASSERT_TRUE(j.contains("error"));
    EXPECT_NE(j["error"].get<std::string>().find("malformed JSON"), std::string::npos) << j.dump();
  }
  EXPECT_NE(r.post("/api/edit", R"({"op":"rotate","joint":99999,"child":1,"axis":[1,0,0],"angle":5})", 400)["error"]
                .get<std::string>()
                .find("does not exist"),
            std::string::npos);
  EXPECT_TRUE(r.post("/api/skeleton", R"({"thinness":"high"})", 400).contains("error"));
  auto c = r.client();
  auto res = c.Get(r.q("/api/nothing"));
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 404);
  EXPECT_TRUE(json::parse(res->body).contains("error"));
  res = c.Get(r.q("/api/mesh?which=frame&time=abc"));
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 400);
  for (const char* job : {"/api/jobs/7", "/api/jobs/99999999999999999999"}) {
    res = c.Get(r.q(job));
    ASSERT_TRUE(res);
    EXPECT_EQ(res->status, 400) << job;
    EXPECT_NE(res->body.find("does not exist"), std::string::npos);
  }
}

// A request of 100,000 nested arrays (200 KB, under the body cap) ended the server with SIGSEGV
// and lost the unsaved work: nesting deeper than the JSON readers allow is a 400 at every route.
TEST(EditServer, DeeplyNestedJsonIsRefusedNotACrash) {
  Running r;
  const std::string deep = std::string(R"({"op":"clear_pose","x":)") + std::string(100000, '[') + std::string(100000, ']') + "}";
  for (const char* route : {"/api/edit", "/api/keys", "/api/skeleton", "/api/save", "/api/load", "/api/export"}) {
    const json j = r.post(route, deep, 400);
    EXPECT_NE(j["error"].get<std::string>().find("nested"), std::string::npos) << route << ": " << j.dump();
  }
  EXPECT_TRUE(r.post("/api/edit", R"({"op":"clear_pose"})").contains("version")) << "still serving";
}

TEST(EditServer, PathsOutsideTheFolderAreRefused) {
  Running r;
  for (const char* f : {"../escape.json", "/tmp/escape.json", "a/../../escape.json"}) {
    const json j = r.post("/api/save", json{{"what", "pose"}, {"file", f}}.dump(), 400);
    EXPECT_NE(j["error"].get<std::string>().find("output folder"), std::string::npos) << j.dump();
    EXPECT_FALSE(fs::exists(r.dir.path().parent_path() / "escape.json"));
  }
  EXPECT_TRUE(r.post("/api/export", json{{"format", "glb"}, {"file", "../x.glb"}}.dump(), 400).contains("error"));
  EXPECT_TRUE(r.post("/api/load", json{{"what", "pose"}, {"file", "../../etc/passwd"}}.dump(), 400).contains("error"));
  // An unwritable folder: a message, not a crash.
  const json j = r.post("/api/export", json{{"format", "bvh"}, {"file", "nowhere/x.bvh"}}.dump(), 500);
  EXPECT_NE(j["error"].get<std::string>().find("not a folder"), std::string::npos);
  const json ok = r.post("/api/save", json{{"what", "pose"}, {"file", "pose.json"}}.dump());
  EXPECT_TRUE(fs::exists(r.dir / "pose.json"));
  EXPECT_EQ(ok["bytes"], fs::file_size(r.dir / "pose.json"));
}

TEST(EditServer, ConcurrentEditsKeepOneConsistentHistory) {
  Running r;
  const json tree = r.post("/api/edit", R"({"op":"clear_pose"})");
  // Limbs: a node and its parent, all over the tree.
  auto c = r.client();
  auto tr = c.Get(r.q("/api/tree"));
  ASSERT_TRUE(tr);
  const json t = json::parse(tr->body);
  std::vector<std::pair<int, int>> limbs;
  for (int i = 1; i < int(t["nodes"]) && limbs.size() < 8; i += 37) limbs.push_back({t["parent"][i].get<int>(), i});
  const int threads = 4, per = 6;
  std::atomic<int> failures{0};
  std::vector<std::thread> pool;
  for (int k = 0; k < threads; ++k)
    pool.emplace_back([&, k] {
      httplib::Client cl("127.0.0.1", r.server->port());
      for (int i = 0; i < per; ++i) {
        const auto [j, ch] = limbs[std::size_t((k * per + i) % int(limbs.size()))];
        const json body{{"op", "rotate"}, {"joint", j}, {"child", ch}, {"axis", {0, 0, 1}}, {"angle", 5 + k + i}};
        auto res = cl.Post(r.q("/api/edit"), body.dump(), "application/json");
        if (!res || res->status != 200) failures++;
        auto m = cl.Get(r.q("/api/mesh?which=posed"));
        if (!m || m->status != 200 || m->body.substr(0, 4) != "VXM1") failures++;
      }
    });
  for (auto& th : pool) th.join();
  EXPECT_EQ(failures, 0);
  const json s = json::parse(c.Get(r.q("/api/state"))->body);
  // Every edit is one step (the first clear_pose too), the version counted each.
  EXPECT_EQ(s["undo"], 1 + threads * per);
  EXPECT_EQ(s["version"], 1 + threads * per);
  // Undoing all of them gives the rest back.
  for (int i = 0; i < threads * per; ++i) r.post("/api/undo", "");
  const json back = r.post("/api/undo", "");
  EXPECT_TRUE(back["pose"]["rotations"].empty());
  EXPECT_EQ(back["counts"]["posed_voxels"], back["counts"]["rest_voxels"]);
  r.post("/api/undo", "", 400);
}

TEST(EditServer, StopsWhileClientsAreConnected) {
  auto r = std::make_unique<Running>();
  auto c = r->client();
  c.set_keep_alive(true);
  ASSERT_TRUE(c.Get(r->q("/api/state")));
  const auto t0 = std::chrono::steady_clock::now();
  r.reset();  // stop() and join while the keep-alive connection is open
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(5));
}

// A request for Host: evil.example was served: a page on a name that DNS points at 127.0.0.1
// could reach the session (the token still stopped it). Only loopback names are answered now.
TEST(EditServer, HostHeaderOfAnotherNameIsRefused) {
  Running r;
  auto c = r.client();
  const std::string port = std::to_string(r.server->port());
  for (const std::string& host : std::vector<std::string>{"evil.example", "evil.example:" + port, "127.0.0.1.evil.example", "localhost.evil.example",
                                 "localhost:80x", "[::1]x", "10.0.0.1:" + port}) {
    auto res = c.Get(r.q("/api/state"), {{"Host", host}});
    ASSERT_TRUE(res) << host;
    EXPECT_EQ(res->status, 403) << host;
    EXPECT_NE(json::parse(res->body)["error"].get<std::string>().find("127.0.0.1 or localhost"), std::string::npos) << host;
  }
  for (const std::string& host : std::vector<std::string>{"127.0.0.1:" + port, "localhost:" + port, "LOCALHOST", "[::1]:" + port, "127.0.0.1"}) {
    auto res = c.Get(r.q("/api/state"), {{"Host", host}});
    ASSERT_TRUE(res) << host;
    EXPECT_EQ(res->status, 200) << host;
  }
}

// 1 GiB sent with Transfer-Encoding: chunked took the server to 3.1 GB: httplib's 16 MiB cap reads
// Content-Length, which a chunked body does not have. Now it is refused before its body is read,
// and no connection reads more than the cap whatever it claims.
TEST(EditServer, ChunkedBodyIsRefusedBeforeItIsRead) {
  Running r;
  Raw raw(r.server->port());
  ASSERT_GE(raw.fd, 0);
  ASSERT_TRUE(raw.send("POST /api/edit?token=secret-token HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                       "Transfer-Encoding: chunked\r\n\r\n"));
  const std::string chunk = "100000\r\n" + std::string(0x100000, '[') + "\r\n";  // 1 MiB chunks
  int sent = 0;
  for (; sent < 64 && raw.send(chunk); ++sent) {
  }
  const std::string answer = raw.read_all(3000);
  EXPECT_NE(answer.find("411"), std::string::npos) << answer.substr(0, 200);
  EXPECT_NE(answer.find("Content-Length"), std::string::npos);
  EXPECT_LT(sent, 64) << "the server read a 64 MiB chunked body";
  EXPECT_TRUE(r.post("/api/edit", R"({"op":"clear_pose"})").contains("version")) << "still serving";
}

// Twenty sockets trickling a header byte every 5 s held the whole pool: GET /api/state waited
// 9-60 s. The read timeout was per read; now a request has a deadline, and the pool has room.
TEST(EditServer, SlowClientsDoNotLockOthersOut) {
  Running r({.token = "secret-token", .header_deadline = std::chrono::milliseconds(1500)});
  std::vector<std::unique_ptr<Raw>> slow;
  for (int i = 0; i < 20; ++i) {
    slow.push_back(std::make_unique<Raw>(r.server->port()));
    ASSERT_GE(slow.back()->fd, 0);
    ASSERT_TRUE(slow.back()->send("G"));
  }
  std::atomic<bool> trickling{true};
  std::thread trickle([&] {
    while (trickling) {
      for (auto& s : slow) s->send("E");
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const auto t0 = std::chrono::steady_clock::now();
  auto c = r.client();
  auto res = c.Get(r.q("/api/state"));
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200);
  EXPECT_LT(s, 1.0) << "a normal client waited " << s << " s behind 20 slow ones";
  // Each slow client loses its connection at its header deadline, though it keeps sending.
  for (auto& sl : slow) EXPECT_TRUE(sl->closed_within(3000));
  trickling = false;
  trickle.join();
}

// A body trickled byte by byte (its headers on time) ends at the request deadline.
TEST(EditServer, RequestDeadlineEndsASlowBody) {
  Running r({.token = "secret-token", .header_deadline = std::chrono::milliseconds(1000),
             .request_deadline = std::chrono::milliseconds(1500)});
  Raw raw(r.server->port());
  ASSERT_TRUE(raw.send("POST /api/edit?token=secret-token HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 1000\r\n\r\n"));
  const auto t0 = std::chrono::steady_clock::now();
  bool closed = false;
  for (int i = 0; i < 40 && !closed; ++i) {
    raw.send("{");
    closed = raw.closed_within(100);
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_TRUE(closed) << "a 4 s trickle of a body was still being read";
  EXPECT_LT(s, 3.5);
  EXPECT_TRUE(r.post("/api/edit", R"({"op":"clear_pose"})").contains("version")) << "still serving";
}

// /api/load opened what an animation's keyframe named by absolute path ("malformed JSON at
// byte 1" for a system file), and told whether a path existed. The editor now reads keyframes
// with inline poses only, and label maps inside its folder only: both answers are the same for a
// file that exists and one that does not.
TEST(EditServer, LoadIsConfinedToTheFolder) {
  Running r;
  auto write = [&](const std::string& name, const json& doc) { std::ofstream(r.dir / name) << doc.dump(); };
  for (const char* target : {"/etc/passwd", "/no/such/file.json"}) {
    write("anim.json", {{"format", "voxrig-animation"}, {"fps", 24}, {"keyframes", {{{"time", 0}, {"pose", target}}}}});
    const json j = r.post("/api/load", R"({"what":"animation","file":"anim.json"})", 400);
    EXPECT_NE(j["error"].get<std::string>().find("inline poses"), std::string::npos) << target << ": " << j.dump();
  }
  const json rot = {{"label", 1}, {"labels", "/etc/hostname"}, {"axis", {1, 0, 0}}, {"angle", 10}};
  for (const char* target : {"/etc/hostname", "/no/such/labels.nrrd", "../labels.nrrd"}) {
    json pose = {{"format", "voxrig-pose"}, {"rotations", {rot}}};
    pose["rotations"][0]["labels"] = target;
    write("pose.json", pose);
    const json j = r.post("/api/load", R"({"what":"pose","file":"pose.json"})", 400);
    EXPECT_NE(j["error"].get<std::string>().find("output folder"), std::string::npos) << target << ": " << j.dump();
    write("anim.json", {{"format", "voxrig-animation"}, {"fps", 24}, {"keyframes", {{{"time", 0}, {"pose", pose}}}}});
    EXPECT_NE(r.post("/api/load", R"({"what":"animation","file":"anim.json"})", 400)["error"].get<std::string>().find("output folder"),
              std::string::npos);
    // The page's own edits go through the same check.
    EXPECT_TRUE(r.post("/api/edit", json{{"op", "set_pose"}, {"pose", pose}}.dump(), 400).contains("error"));
  }
}

// A 300-character file name answered 500 "internal error: filesystem error"; it is the client's
// mistake, a 400 that says what is wrong.
TEST(EditServer, OverlongFileNameIs400WithTheReason) {
  Running r;
  const json j = r.post("/api/save", json{{"what", "pose"}, {"file", std::string(300, 'a') + ".json"}}.dump(), 400);
  EXPECT_NE(j["error"].get<std::string>().find("at most 255 bytes"), std::string::npos) << j.dump();
  EXPECT_TRUE(r.post("/api/export", json{{"format", "glb"}, {"file", std::string(300, 'b') + ".glb"}}.dump(), 400).contains("error"));
}

namespace {

// The kernel's count of connections dropped because a listener's accept queue was full
// (TcpExt ListenOverflows in /proc/net/netstat, for the whole machine).
long listen_overflows() {
  std::ifstream in("/proc/net/netstat");
  std::string keys, values;
  while (std::getline(in, keys) && std::getline(in, values)) {
    if (keys.rfind("TcpExt:", 0) != 0) continue;
    std::istringstream k(keys), v(values);
    std::string key, value;
    while (k >> key && v >> value)
      if (key == "ListenOverflows") return std::stol(value);
  }
  return -1;
}

}  // namespace

// httplib listens with a backlog of 5: of 64 connections opened at once (a page opens 6, a
// script more) the kernel dropped the handshakes past the queue, and those clients waited a
// second or more for a retransmitted SYN-ACK. The server widens its backlog, so none is dropped.
TEST(EditServer, BurstOfConnectionsIsNotDroppedByTheListenBacklog) {
  Running r;
  const long before = listen_overflows();
  ASSERT_GE(before, 0) << "no TcpExt ListenOverflows in /proc/net/netstat";
  std::vector<int> fds;
  for (int i = 0; i < 64; ++i) {
    const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(std::uint16_t(r.server->port()));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    (void)::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);  // in progress, all at once
    fds.push_back(fd);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const std::string get = "GET " + r.q("/api/state") + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n";
  int answered = 0;
  for (const int fd : fds) {
    pollfd w{fd, POLLOUT, 0};
    if (::poll(&w, 1, 20000) == 1 && ::send(fd, get.data(), get.size(), MSG_NOSIGNAL) == ssize_t(get.size())) {
      pollfd p{fd, POLLIN, 0};
      char buf[16] = {};
      if (::poll(&p, 1, 20000) == 1 && ::recv(fd, buf, 12, 0) == 12 && std::string(buf, 12) == "HTTP/1.1 200") ++answered;
    }
    ::close(fd);
  }
  EXPECT_EQ(answered, 64);
  EXPECT_EQ(listen_overflows() - before, 0) << "handshakes dropped at the listener";
}
