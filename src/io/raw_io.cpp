// Headerless samples: the caller gives the layout; the file size must match it exactly.
#include <algorithm>
#include <fstream>
#include <system_error>

#include "voxrig/core/error.hpp"
#include "voxrig/io/raw_io.hpp"

namespace fs = std::filesystem;

namespace voxrig {

AnyGrid read_raw(const fs::path& path, const RawLayout& L) {
  const std::string p = path.string();
  Geometry g;
  g.dims = L.dims;
  g.spacing = L.spacing;
  g.origin = L.origin;
  try {
    g.validate();
  } catch (const InvalidData& e) {
    throw InvalidArgument("'" + p + "': " + e.what());
  }
  std::error_code ec;
  const auto size = fs::file_size(path, ec);
  if (ec) throw IoError("'" + p + "': cannot read: " + ec.message());
  const std::size_t need = g.voxel_count() * voxel_size(L.type);
  if (size < L.header_bytes + need)
    throw InvalidData("'" + p + "': truncated: " + std::to_string(size) + " bytes, the layout needs " +
                      std::to_string(L.header_bytes + need));
  if (size > L.header_bytes + need)
    throw InvalidData("'" + p + "': " + std::to_string(size) + " bytes do not match the layout (" +
                      std::to_string(L.header_bytes + need) + " bytes)");
  AnyGrid out = make_grid(L.type, g);
  std::ifstream f(path, std::ios::binary);
  if (!f) throw IoError("'" + p + "': cannot open for reading");
  f.seekg(std::streamoff(L.header_bytes));
  char* dst = std::visit([](auto& x) { return reinterpret_cast<char*>(x.data()); }, out);
  f.read(dst, std::streamsize(need));
  if (!f) throw InvalidData("'" + p + "': truncated pixel data");
  const std::size_t w = voxel_size(L.type);
  if (L.big_endian && w > 1)
    for (std::size_t i = 0; i < need; i += w) std::reverse(dst + i, dst + i + w);
  return out;
}

void write_raw(const fs::path& staged, const AnyGrid& v) {
  std::ofstream f(staged, std::ios::binary);
  if (!f) throw IoError("cannot open '" + staged.filename().string() + "' for writing");
  std::visit(
      [&](const auto& x) {
        f.write(reinterpret_cast<const char*>(x.data()), std::streamsize(x.size() * sizeof(x.data()[0])));
      },
      v);
  f.flush();
  if (!f) throw IoError("cannot write '" + staged.filename().string() + "'");
}

}  // namespace voxrig
