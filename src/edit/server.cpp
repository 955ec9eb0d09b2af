#include "voxrig/edit/server.hpp"

#include "../core/json_util.hpp"

#include <httplib.h>

#include <chrono>
#include <cmath>
#include <mutex>
#include <thread>
#include <cstdio>
#include <random>
#include <string_view>

#include "voxrig/core/error.hpp"

#if VOXRIG_HAVE_WEB
// The page, embedded at build time (web/, bundled by esbuild; src/edit/web_assets.S.in).
extern "C" const char voxrig_web_index_html[], voxrig_web_index_html_end[];
extern "C" const char voxrig_web_app_js[], voxrig_web_app_js_end[];
#endif

namespace voxrig {

using json = nlohmann::json;

bool edit_page_available() { return VOXRIG_HAVE_WEB != 0; }

namespace {

std::string random_token() {
  std::random_device rd;
  static const char* hex = "0123456789abcdef";
  std::string t;
  for (int i = 0; i < 8; ++i) {
    const unsigned v = rd();
    for (int b = 0; b < 4; ++b) t += hex[(v >> (8 * b + 4)) & 15], t += hex[(v >> (8 * b)) & 15];
  }
  return t;
}

// Equal in time independent of where the strings first differ.
bool same_secret(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  unsigned char d = 0;
  for (std::size_t i = 0; i < a.size(); ++i) d |= static_cast<unsigned char>(a[i] ^ b[i]);
  return d == 0;
}

void send_json(httplib::Response& res, const json& j, int status = 200) {
  res.status = status;
  res.set_header("Cache-Control", "no-store");
  // Messages may quote bytes of a request that are not UTF-8: replace them rather than throw.
  res.set_content(j.dump(-1, ' ', false, json::error_handler_t::replace), "application/json");
}

void send_error(httplib::Response& res, int status, const std::string& msg) { send_json(res, {{"error", msg}}, status); }

json body_json(const httplib::Request& req) {
  if (req.body.empty()) return json::object();
  try {
    return json_util::parse_depth_limited(req.body);
  } catch (const json_util::TooDeep& e) {
    throw InvalidArgument(std::string("malformed JSON: ") + e.what());
  } catch (const json::exception& e) {  // a syntax error, or a number out of range (1e999)
    std::string what = e.what();
    if (auto p = what.find("parse error"); p != std::string::npos) what = what.substr(p);
    throw InvalidArgument("malformed JSON: " + what);
  }
}

std::optional<double> time_param(const httplib::Request& req) {
  if (!req.has_param("time")) return std::nullopt;
  const std::string v = req.get_param_value("time");
  char* end = nullptr;
  const double t = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != '\0' || !std::isfinite(t)) throw InvalidArgument("'time' must be a number of seconds");
  return t;
}

}  // namespace

struct EditServer::Impl {
  EditSession& session;
  ServerOptions opt;
  httplib::Server svr;
  int port = 0;
  std::mutex run_mu;
  bool started = false, finished = false, stop_asked = false;
  explicit Impl(EditSession& s) : session(s) {}

  // Runs one API handler: its JSON (or bytes) on success, the error classes as status codes.
  template <class F>
  void guarded(httplib::Response& res, F&& f) {
    const auto t0 = std::chrono::steady_clock::now();
    try {
      f();
    } catch (const InvalidArgument& e) {
      send_error(res, 400, e.what());
    } catch (const InvalidData& e) {
      send_error(res, 400, e.what());
    } catch (const IoError& e) {
      send_error(res, 500, e.what());
    } catch (const Cancelled&) {
      send_error(res, 503, "the server is stopping");
    } catch (const std::bad_alloc&) {
      send_error(res, 500, "out of memory");
    } catch (const std::exception& e) {
      send_error(res, 500, std::string("internal error: ") + e.what());
    }
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    res.set_header("Server-Timing", "voxrig;dur=" + std::to_string(ms));
  }

  void routes() {
    svr.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
      std::string t = req.has_param("token") ? req.get_param_value("token") : req.get_header_value("X-Voxrig-Token");
      if (!same_secret(t, opt.token)) {
        send_error(res, 403, "this request does not carry the session's token (open the URL voxrig edit printed)");
        return httplib::Server::HandlerResponse::Handled;
      }
      return httplib::Server::HandlerResponse::Unhandled;
    });
    svr.Get("/", [this](const httplib::Request&, httplib::Response& res) {
#if VOXRIG_HAVE_WEB
      std::string html(voxrig_web_index_html, voxrig_web_index_html_end);
      for (std::size_t p; (p = html.find("__VOXRIG_TOKEN__")) != std::string::npos;) html.replace(p, 16, opt.token);
      res.set_header("Cache-Control", "no-store");
      res.set_content(html, "text/html; charset=utf-8");
#else
      res.set_content("<!DOCTYPE html><p>This voxrig was built without the editor's page.</p>", "text/html");
#endif
    });
    svr.Get("/app.js", [](const httplib::Request&, httplib::Response& res) {
#if VOXRIG_HAVE_WEB
      res.set_content(std::string(voxrig_web_app_js, voxrig_web_app_js_end), "text/javascript; charset=utf-8");
#else
      send_error(res, 404, "no page in this build");
#endif
    });
    svr.Get("/favicon.ico", [](const httplib::Request&, httplib::Response& res) { res.status = 204; });
    svr.Get("/api/state", [this](const httplib::Request&, httplib::Response& res) {
      guarded(res, [&] { send_json(res, session.state()); });
    });
    svr.Get("/api/tree", [this](const httplib::Request& req, httplib::Response& res) {
      guarded(res, [&] {
        const std::string which = req.has_param("which") ? req.get_param_value("which") : "posed";
        send_json(res, session.tree(which, time_param(req)));
      });
    });
    svr.Get("/api/mesh", [this](const httplib::Request& req, httplib::Response& res) {
      guarded(res, [&] {
        const std::string which = req.has_param("which") ? req.get_param_value("which") : "posed";
        res.set_header("Cache-Control", "no-store");
        res.set_content(session.mesh(which, time_param(req)), "application/octet-stream");
      });
    });
    // A change answers the new state; with "tree": true in the body also the posed tree (as
    // GET /api/tree gives it) under "tree", saving the page a round trip.
    auto post = [this](const char* path, auto call) {
      svr.Post(path, [this, call](const httplib::Request& req, httplib::Response& res) {
        guarded(res, [&] {
          const json body = body_json(req);
          json out = call(body);
          if (body.is_object() && body.value("tree", false) == true && out.is_object() && out.contains("version"))
            out["tree"] = session.tree("posed");
          send_json(res, out);
        });
      });
    };
    post("/api/skeleton", [this](const json& b) { return session.set_skeleton(b); });
    post("/api/edit", [this](const json& b) { return session.edit(b); });
    post("/api/keys", [this](const json& b) { return session.keys(b); });
    post("/api/undo", [this](const json&) { return session.undo(); });
    post("/api/redo", [this](const json&) { return session.redo(); });
    post("/api/save", [this](const json& b) { return session.save(b); });
    post("/api/load", [this](const json& b) { return session.load(b); });
    post("/api/export", [this](const json& b) { return session.start_export(b); });
    svr.Get(R"(/api/jobs/(\d+))", [this](const httplib::Request& req, httplib::Response& res) {
      guarded(res, [&] {
        const std::string id = req.matches[1];
        if (id.size() > 9) throw InvalidArgument("job " + id + " does not exist");
        send_json(res, session.job(std::stoi(id)));
      });
    });
    svr.set_error_handler([](const httplib::Request&, httplib::Response& res) {
      if (res.status == 404 && res.body.empty()) send_error(res, 404, "no such route (see docs/edit-api.md)");
    });
  }
};

EditServer::EditServer(EditSession& session, const ServerOptions& opt) : impl_(std::make_unique<Impl>(session)) {
  Impl& s = *impl_;
  s.opt = opt;
  if (s.opt.token.empty()) s.opt.token = random_token();
  if (opt.port < 0 || opt.port > 65535) throw InvalidArgument("the port must be in 0..65535");
  if (opt.threads < 1 || opt.threads > 64) throw InvalidArgument("the server needs 1..64 threads");
  const int threads = opt.threads;
  s.svr.new_task_queue = [threads] { return new httplib::ThreadPool(std::size_t(threads)); };
  s.svr.set_payload_max_length(std::size_t(16) << 20);
  s.svr.set_read_timeout(10, 0);
  s.svr.set_keep_alive_timeout(2);
  // SO_REUSEADDR only: httplib's default adds SO_REUSEPORT, which would let a second server
  // share the port (and take half the page's requests) instead of being refused.
  s.svr.set_socket_options([](socket_t sock) {
    int yes = 1;
    setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, reinterpret_cast<const void*>(&yes), sizeof(yes));
  });
  s.routes();
  if (opt.port == 0) {
    s.port = s.svr.bind_to_any_port("127.0.0.1");
    if (s.port <= 0) throw IoError("cannot open a port on 127.0.0.1");
  } else {
    if (!s.svr.bind_to_port("127.0.0.1", opt.port))
      throw IoError("cannot listen on 127.0.0.1:" + std::to_string(opt.port) + " (is it in use?)");
    s.port = opt.port;
  }
}

EditServer::~EditServer() { stop(); }

int EditServer::port() const { return impl_->port; }
const std::string& EditServer::token() const { return impl_->opt.token; }
std::string EditServer::url() const {
  return "http://127.0.0.1:" + std::to_string(impl_->port) + "/?token=" + impl_->opt.token;
}
void EditServer::run() {
  Impl& s = *impl_;
  {
    std::lock_guard<std::mutex> lock(s.run_mu);
    if (s.stop_asked || s.started) return;
    s.started = true;
  }
  s.svr.listen_after_bind();
  std::lock_guard<std::mutex> lock(s.run_mu);
  s.finished = true;
}

void EditServer::stop() {
  Impl& s = *impl_;
  {
    std::lock_guard<std::mutex> lock(s.run_mu);
    s.stop_asked = true;
    if (!s.started || s.finished) return;
  }
  // run() has begun: wait until the listener is up (or gone), then close it.
  for (int i = 0; i < 2000; ++i) {
    if (s.svr.is_running()) {
      s.svr.stop();
      return;
    }
    {
      std::lock_guard<std::mutex> lock(s.run_mu);
      if (s.finished) return;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  s.svr.stop();
}

}  // namespace voxrig
