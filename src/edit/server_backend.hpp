#pragma once
// The table the server backend hands back (core/plugin.hpp): libvoxrig_server.so, entry
// voxrig_edit_server, filled by backend_server.cpp; EditServer (edit/server.cpp) holds one
// backend::ServerImpl through it and forwards every call.
#include <string>

#include "voxrig/edit/server.hpp"

namespace voxrig::backend {
struct ServerImpl;
}  // namespace voxrig::backend

namespace voxrig::detail {

struct ServerTable {
  backend::ServerImpl* (*create)(EditSession&, const ServerOptions&);  // binds the port; throws as EditServer's constructor
  void (*destroy)(backend::ServerImpl*);                               // stops it first
  int (*port)(const backend::ServerImpl*);
  const std::string& (*token)(const backend::ServerImpl*);
  void (*run)(backend::ServerImpl*);
  void (*stop)(backend::ServerImpl*);
};

}  // namespace voxrig::detail
