// The editor's HTTP server (libvoxrig_server.so, core/plugin.hpp): cpp-httplib, which loads
// OpenSSL at start, behind voxrig's deadline stream, the Host and token checks and the JSON API.
// edit/server.cpp's EditServer forwards to the table at the end.
#include "voxrig/edit/server.hpp"
#include "server_backend.hpp"

#include "../core/json_util.hpp"

#include <httplib.h>
#include <poll.h>
#include <sys/socket.h>
#include <arpa/inet.h>
#include <netinet/in.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <mutex>
#include <thread>
#include <cstdio>
#include <cstring>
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

// ---- connections with deadlines -------------------------------------------------------------
//
// httplib's read timeout is per read: a client that sends a header byte every few seconds holds a
// request thread for ever, and twenty of them held the whole pool. Each connection here runs
// through DeadlineStream instead of httplib's socket stream, with deadlines per request: the
// headers within Limits::header of the request's first byte, the whole request within
// Limits::request, the response written within Limits::response, and at most
// Limits::max_request_bytes read (a chunked body has no Content-Length for httplib's cap to
// check). A client past a deadline loses its connection and its thread goes back to the pool.

using Clock = std::chrono::steady_clock;

struct Limits {
  std::chrono::milliseconds keep_alive{2000};  // idle wait for a connection's next request
  std::chrono::milliseconds header{3000};
  std::chrono::milliseconds request{20000};
  std::chrono::milliseconds response{20000};
  std::size_t max_request_bytes = (std::size_t(16) << 20) + (std::size_t(64) << 10);
};

class DeadlineStream final : public httplib::Stream {
 public:
  DeadlineStream(socket_t sock, const Limits& limits) : sock_(sock), limits_(limits) {}

  /// Waits up to Limits::keep_alive for the next request's first byte; false when none comes or
  /// the server stops (`listening` turns invalid).
  bool next_request(const std::atomic<socket_t>& listening) {
    const auto until = Clock::now() + limits_.keep_alive;
    while (listening != INVALID_SOCKET && off_ == end_) {  // a pipelined request may be buffered
      const auto left = until - Clock::now();
      if (left <= Clock::duration::zero()) return false;
      const int ms = int(std::min<long long>(100, std::chrono::duration_cast<std::chrono::milliseconds>(left).count() + 1));
      pollfd p{sock_, POLLIN, 0};
      const int r = ::poll(&p, 1, ms);
      if (r > 0) break;
      if (r < 0 && errno != EINTR) return false;
    }
    if (listening == INVALID_SOCKET) return false;
    start_ = Clock::now();
    bytes_ = end_ - off_;  // what the previous request left in the buffer belongs to this one
    matched_ = 0;
    header_done_ = false;
    writing_ = false;
    return true;
  }

  bool is_readable() const override { return off_ < end_ || wait(POLLIN, read_deadline()); }
  bool is_writable() const override { return wait(POLLOUT, write_deadline()); }

  // httplib reads header lines a byte at a time: serve them from a buffer, as its own stream does.
  ssize_t read(char* ptr, size_t size) override {
    if (off_ == end_) {
      if (bytes_ >= limits_.max_request_bytes) return -1;
      if (!wait(POLLIN, read_deadline())) return -1;
      ssize_t n;
      do n = ::recv(sock_, buf_, std::min(sizeof buf_, limits_.max_request_bytes - bytes_), 0);
      while (n < 0 && errno == EINTR);
      if (n <= 0) return n;
      bytes_ += std::size_t(n);
      off_ = 0;
      end_ = std::size_t(n);
    }
    const std::size_t n = std::min(size, end_ - off_);
    std::memcpy(ptr, buf_ + off_, n);
    off_ += n;
    for (std::size_t i = 0; i < n && !header_done_; ++i) {  // the blank line that ends the headers
      static constexpr char end[] = "\r\n\r\n";
      matched_ = ptr[i] == end[matched_] ? matched_ + 1 : (ptr[i] == '\r' ? 1 : 0);
      header_done_ = matched_ == 4;
    }
    return ssize_t(n);
  }

  ssize_t write(const char* ptr, size_t size) override {
    if (!writing_) writing_ = true, write_start_ = Clock::now();
    if (!wait(POLLOUT, write_deadline())) return -1;
    ssize_t n;
    do n = ::send(sock_, ptr, size, MSG_NOSIGNAL);
    while (n < 0 && errno == EINTR);
    return n;
  }

  void get_remote_ip_and_port(std::string& ip, int& port) const override { address(::getpeername, ip, port); }
  void get_local_ip_and_port(std::string& ip, int& port) const override { address(::getsockname, ip, port); }
  socket_t socket() const override { return sock_; }

 private:
  Clock::time_point read_deadline() const { return start_ + (header_done_ ? limits_.request : limits_.header); }
  Clock::time_point write_deadline() const { return (writing_ ? write_start_ : Clock::now()) + limits_.response; }

  bool wait(short events, Clock::time_point until) const {
    for (;;) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(until - Clock::now()).count();
      if (left <= 0) return false;
      pollfd p{sock_, events, 0};
      const int r = ::poll(&p, 1, int(std::min<long long>(left, 1000)));
      if (r > 0) return (p.revents & (events | POLLHUP | POLLERR)) != 0;
      if (r < 0 && errno != EINTR) return false;
    }
  }

  template <class F>
  void address(F get, std::string& ip, int& port) const {
    sockaddr_storage a{};
    socklen_t len = sizeof a;
    ip.clear();
    port = 0;
    if (get(sock_, reinterpret_cast<sockaddr*>(&a), &len) != 0) return;
    char buf[INET6_ADDRSTRLEN] = {};
    if (a.ss_family == AF_INET) {
      const auto* v4 = reinterpret_cast<const sockaddr_in*>(&a);
      ::inet_ntop(AF_INET, &v4->sin_addr, buf, sizeof buf);
      port = ntohs(v4->sin_port);
    } else if (a.ss_family == AF_INET6) {
      const auto* v6 = reinterpret_cast<const sockaddr_in6*>(&a);
      ::inet_ntop(AF_INET6, &v6->sin6_addr, buf, sizeof buf);
      port = ntohs(v6->sin6_port);
    }
    ip = buf;
  }

  socket_t sock_;
  const Limits& limits_;
  Clock::time_point start_{}, write_start_{};
  std::size_t bytes_ = 0;  // received in this request
  char buf_[4096];
  std::size_t off_ = 0, end_ = 0;
  int matched_ = 0;
  bool header_done_ = false, writing_ = false;
};

// httplib's server with each connection served through a DeadlineStream (httplib's own
// keep-alive loop, re-done around its protected process_request).
class GuardedServer final : public httplib::Server {
 public:
  Limits limits;

  // httplib listens with a backlog of 5 connections (its compiled-in default). A page opens
  // up to 6 at once and a script more, and every connection past the 5th had its handshake
  // dropped by the kernel (counted in ListenOverflows), then waited a second or more for a
  // retransmitted SYN-ACK: a burst of 64 took 1.7 s with 169 drops. listen() on the bound
  // socket again sets the backlog to the system's maximum.
  void widen_backlog() {
    if (::listen(svr_sock_, SOMAXCONN) != 0) throw IoError("cannot listen on 127.0.0.1: " + std::string(std::strerror(errno)));
  }

 private:
  bool process_and_close_socket(socket_t sock) override {
    bool ok = true;
    {
      DeadlineStream strm(sock, limits);
      for (std::size_t left = keep_alive_max_count_; left > 0 && strm.next_request(svr_sock_); --left) {
        bool closed = false;
        ok = process_request(strm, left == 1, closed, nullptr);
        if (!ok || closed) break;
      }
    }
    ::shutdown(sock, SHUT_RDWR);
    ::close(sock);
    return ok;
  }
};

// The Host header names this machine's loopback interface (as Jupyter checks it): a page on
// another name that DNS points at 127.0.0.1 (rebinding) is refused even before its token is.
bool loopback_host(std::string host) {
  if (host.empty()) return true;  // HTTP/1.0 without Host: no browser sends that
  std::transform(host.begin(), host.end(), host.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  std::string name = host;
  if (host.front() == '[') {  // [::1]:port
    const auto close = host.find(']');
    if (close == std::string::npos) return false;
    name = host.substr(0, close + 1);
    const std::string rest = host.substr(close + 1);
    if (!rest.empty() && (rest[0] != ':' || rest.find_first_not_of("0123456789", 1) != std::string::npos)) return false;
  } else if (const auto colon = host.find(':'); colon != std::string::npos) {
    name = host.substr(0, colon);
    if (host.find_first_not_of("0123456789", colon + 1) != std::string::npos) return false;
  }
  return name == "127.0.0.1" || name == "localhost" || name == "[::1]";
}

}  // namespace

namespace backend {

struct ServerImpl {
  EditSession& session;
  ServerOptions opt;
  GuardedServer svr;
  int port = 0;
  std::mutex run_mu;
  bool started = false, finished = false, stop_asked = false;
  explicit ServerImpl(EditSession& s) : session(s) {}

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
      if (!loopback_host(req.get_header_value("Host"))) {
        send_error(res, 403, "this server answers requests for 127.0.0.1 or localhost only, not for Host '" +
                                 req.get_header_value("Host").substr(0, 100) + "'");
        res.set_header("Connection", "close");
        return httplib::Server::HandlerResponse::Handled;
      }
      std::string t = req.has_param("token") ? req.get_param_value("token") : req.get_header_value("X-Voxrig-Token");
      if (!same_secret(t, opt.token)) {
        send_error(res, 403, "this request does not carry the session's token (open the URL voxrig edit printed)");
        return httplib::Server::HandlerResponse::Handled;
      }
      // Bodies come with a Content-Length, which the 16 MiB cap checks before reading; a chunked
      // body would be read to its end first (the stream's byte cap stops it, this says why).
      if (req.has_header("Transfer-Encoding")) {
        send_error(res, 411, "send the body with a Content-Length (chunked bodies are not accepted)");
        res.set_header("Connection", "close");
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
      if (!res.body.empty()) return;
      if (res.status == 404) send_error(res, 404, "no such route (see docs/edit-api.md)");
      else if (res.status == 413) send_error(res, 413, "the body is over 16 MiB");
      else if (res.status >= 400) send_error(res, res.status, "malformed HTTP request");
    });
  }
};

ServerImpl* make_server(EditSession& session, const ServerOptions& opt) {
  auto impl = std::make_unique<ServerImpl>(session);
  ServerImpl& s = *impl;
  s.opt = opt;
  if (s.opt.token.empty()) s.opt.token = random_token();
  if (opt.port < 0 || opt.port > 65535) throw InvalidArgument("the port must be in 0..65535");
  if (opt.threads < 1 || opt.threads > 64) throw InvalidArgument("the server needs 1..64 threads");
  const int threads = opt.threads;
  s.svr.new_task_queue = [threads] { return new httplib::ThreadPool(std::size_t(threads)); };
  s.svr.set_payload_max_length(std::size_t(16) << 20);
  if (opt.header_deadline.count() <= 0 || opt.request_deadline < opt.header_deadline || opt.response_deadline.count() <= 0)
    throw InvalidArgument("the server's deadlines must be positive, the request's at least the headers'");
  s.svr.limits.header = opt.header_deadline;
  s.svr.limits.request = opt.request_deadline;
  s.svr.limits.response = opt.response_deadline;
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
  s.svr.widen_backlog();
  return impl.release();
}

int server_port(const ServerImpl* s) { return s->port; }
const std::string& server_token(const ServerImpl* s) { return s->opt.token; }

void run_server(ServerImpl* impl) {
  ServerImpl& s = *impl;
  {
    std::lock_guard<std::mutex> lock(s.run_mu);
    if (s.stop_asked || s.started) return;
    s.started = true;
  }
  s.svr.listen_after_bind();
  std::lock_guard<std::mutex> lock(s.run_mu);
  s.finished = true;
}

void stop_server(ServerImpl* impl) {
  ServerImpl& s = *impl;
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

void destroy_server(ServerImpl* s) {
  stop_server(s);
  delete s;
}

}  // namespace backend

}  // namespace voxrig

// The backend's entry (core/plugin.hpp): the table edit/server.cpp forwards to.
extern "C" const void* voxrig_edit_server() {
  namespace b = voxrig::backend;
  static const voxrig::detail::ServerTable table{&b::make_server, &b::destroy_server, &b::server_port, &b::server_token,
                                                 &b::run_server, &b::stop_server};
  return &table;
}
