#include "voxrig/core/plugin.hpp"

#include <dlfcn.h>

#include <filesystem>
#include <map>
#include <mutex>
#include <utility>

#include "voxrig/core/error.hpp"

namespace fs = std::filesystem;

namespace voxrig {

namespace {

struct Loaded {
  std::mutex mutex;
  std::vector<std::pair<std::string, void*>> libraries;  // in load order
  std::map<std::string, const void*> tables;             // "library/entry" -> table
};

Loaded& loaded() {
  static Loaded* l = new Loaded;  // never destroyed: backends outlive every static
  return *l;
}

// The folder of the library this function is in (libvoxrig_core.so).
fs::path own_folder() {
  Dl_info info{};
  if (::dladdr(reinterpret_cast<void*>(&own_folder), &info) == 0 || info.dli_fname == nullptr)
    throw IoError("cannot find the folder of libvoxrig_core.so, where voxrig's backends are");
  return fs::path(info.dli_fname).parent_path();
}

void* open_library(Loaded& l, const std::string& library) {
  for (const auto& [name, handle] : l.libraries)
    if (name == library) return handle;
  const fs::path path = own_folder() / ("libvoxrig_" + library + ".so");
  void* handle = ::dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (handle == nullptr) {
    const char* why = ::dlerror();
    throw IoError("cannot load voxrig's " + library + " backend '" + path.string() + "': " + (why ? why : "unknown reason"));
  }
  l.libraries.emplace_back(library, handle);
  return handle;
}

}  // namespace

const void* backend_table(const std::string& library, const std::string& entry) {
  Loaded& l = loaded();
  const std::lock_guard<std::mutex> lock(l.mutex);
  const std::string key = library + "/" + entry;
  if (const auto it = l.tables.find(key); it != l.tables.end()) return it->second;
  void* handle = open_library(l, library);
  using Entry = const void* (*)();
  void* symbol = ::dlsym(handle, ("voxrig_" + entry).c_str());
  if (symbol == nullptr)
    throw IoError("voxrig's " + library + " backend has no entry 'voxrig_" + entry + "' (a library of another build?)");
  const void* table = reinterpret_cast<Entry>(symbol)();
  l.tables.emplace(key, table);
  return table;
}

std::vector<std::string> loaded_backends() {
  Loaded& l = loaded();
  const std::lock_guard<std::mutex> lock(l.mutex);
  std::vector<std::string> out;
  for (const auto& lib : l.libraries) out.push_back(lib.first);
  return out;
}

}  // namespace voxrig
