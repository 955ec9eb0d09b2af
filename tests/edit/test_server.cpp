// The editor's HTTP server through a real client on 127.0.0.1: the token, errors as JSON,
// confinement of files, concurrent edits and a clean stop.
#include <gtest/gtest.h>

#include <atomic>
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
  Running() {
    write_volume(dir / "insect.nrrd", AnyGrid(generate_insect().mask));
    EditOptions o;
    o.out_dir = dir.path();
    session = std::make_unique<EditSession>(VolumeSource{(dir / "insect.nrrd").string()}, o);
    server = std::make_unique<EditServer>(*session, ServerOptions{.token = "secret-token"});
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

}  // namespace

TEST(EditServer, UrlHasTheTokenAndA127Address) {
  Running r;
  EXPECT_EQ(r.server->url(), "http://127.0.0.1:" + std::to_string(r.server->port()) + "/?token=secret-token");
  EXPECT_GT(r.server->port(), 0);
  // A token made up by the server is 128 bits of hex, different each time.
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
