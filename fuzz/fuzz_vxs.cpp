// .vxs files: the input is a file whose last four bytes are replaced by the CRC-32 of the rest,
// so mutations reach the header and body decoders instead of stopping at the checksum (which
// the tests cover on their own). Decodes, and builds the tree where the file allows it.
#include <zlib.h>

#include <vector>

#include "fuzz_common.hpp"
#include "voxrig/codec/vxs.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::vector<std::uint8_t> b(data, data + size);
  if (b.size() >= 12) {
    const uLong c = crc32(crc32(0L, Z_NULL, 0), b.data(), uInt(b.size() - 4));
    for (int i = 0; i < 4; ++i) b[b.size() - 4 + std::size_t(i)] = std::uint8_t(c >> (8 * i));
  }
  return voxrig::fuzz::guarded([&] {
    const voxrig::Decompressed d = voxrig::decompress(b);
    if (d.info.grid.voxel_count() <= 64 * 64 * 64) (void)voxrig::tree_of(d);
  });
}
