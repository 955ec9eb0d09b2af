#pragma once
// The editor's HTTP server: the page and the JSON API over one EditSession (docs/edit-api.md).
//
// Serves on 127.0.0.1 only (a random free port unless one is asked for). Every request, the page
// included, must carry the session's token (query `token=` or header `X-Voxrig-Token`), a random
// 256-bit value unless one is given: without it the answer is 403, so other users and web pages
// on the machine cannot drive the session. Its Host header must name the loopback interface
// (127.0.0.1, localhost, [::1]), else 403 before the token is even looked at (DNS rebinding).
// JSON in and out; meshes as "VXM1" bytes (edit/mesh.hpp). Errors answer 400 (a bad request:
// malformed or too deeply nested JSON, an unknown node, a non-finite rotation, a path outside the
// output folder), 404 (no such route), 411 (a chunked body), 413 (a body over 16 MiB) or 500 (an
// I/O failure), each with {"error": "one line"}; the session stays as it was.
// Requests run on a thread pool; the session serialises them. Each connection reads through
// deadlines (headers, whole request, response; ServerOptions) and a byte cap, so a slow, silent
// or endless client loses its connection instead of holding a thread.
#include <atomic>
#include <memory>
#include <chrono>
#include <string>

#include "voxrig/edit/session.hpp"

namespace voxrig {

struct ServerOptions {
  int port = 0;        // 0 = a free port chosen by the system
  std::string token;   // empty = a random one
  /// Per request: its headers within header_deadline of its first byte, all of it within
  /// request_deadline, the response written within response_deadline; past one the connection
  /// is closed (a slow client cannot hold a thread).
  std::chrono::milliseconds header_deadline{3000}, request_deadline{20000}, response_deadline{20000};
  int threads = 48;    // request threads: a browser keeps up to 6 connections open, and a slow or
                       // silent client holds one for 3 s at most (its header deadline)
};

/// True when this build holds the editor's page (it is built from npm packages at build time).
bool edit_page_available();

class EditServer {
 public:
  /// Binds 127.0.0.1:port at once; IoError when the port cannot be had.
  EditServer(EditSession& session, const ServerOptions& opt = {});
  ~EditServer();
  EditServer(const EditServer&) = delete;
  EditServer& operator=(const EditServer&) = delete;

  int port() const;
  const std::string& token() const;
  /// http://127.0.0.1:PORT/?token=TOKEN
  std::string url() const;
  /// Serves until stop() (from any thread).
  void run();
  void stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace voxrig
