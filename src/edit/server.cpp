// The editor's server: EditServer forwards to the server backend (backend_server.cpp,
// libvoxrig_server.so, cpp-httplib and OpenSSL), loaded when the first server is made, so that
// no other command pays for loading them.
#include "voxrig/edit/server.hpp"

#include "server_backend.hpp"
#include "voxrig/core/plugin.hpp"

namespace voxrig {

bool edit_page_available() { return VOXRIG_HAVE_WEB != 0; }

struct EditServer::Impl {
  const detail::ServerTable& t;
  backend::ServerImpl* server;
};

EditServer::EditServer(EditSession& session, const ServerOptions& opt) {
  const auto& t = backend_functions<detail::ServerTable>("server", "edit_server");
  impl_ = std::make_unique<Impl>(Impl{t, t.create(session, opt)});
}

EditServer::~EditServer() { impl_->t.destroy(impl_->server); }

int EditServer::port() const { return impl_->t.port(impl_->server); }
const std::string& EditServer::token() const { return impl_->t.token(impl_->server); }
std::string EditServer::url() const { return "http://127.0.0.1:" + std::to_string(port()) + "/?token=" + token(); }
void EditServer::run() { impl_->t.run(impl_->server); }
void EditServer::stop() { impl_->t.stop(impl_->server); }

}  // namespace voxrig
