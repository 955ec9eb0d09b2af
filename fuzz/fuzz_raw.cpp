// Raw samples: the first 12 bytes choose the layout (dims, type, endianness, header bytes) as a
// user's flags would; the rest is the file.
#include <cstring>

#include "fuzz_common.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/io/volume_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 12) return 0;
  voxrig::RawLayout L;
  std::uint16_t d[3];
  std::memcpy(d, data, 6);
  for (int a = 0; a < 3; ++a) L.dims[std::size_t(a)] = int(d[a] % 300) - 2;  // zero and negative too
  const voxrig::VoxelType types[] = {voxrig::VoxelType::u8,  voxrig::VoxelType::i8,  voxrig::VoxelType::u16,
                                     voxrig::VoxelType::i16, voxrig::VoxelType::u32, voxrig::VoxelType::i32,
                                     voxrig::VoxelType::f32, voxrig::VoxelType::f64};
  L.type = types[data[6] % 8];
  L.big_endian = data[7] & 1;
  std::uint32_t hb;
  std::memcpy(&hb, data + 8, 4);
  L.header_bytes = hb % 4096;
  const auto p = voxrig::fuzz::write_input(data + 12, size - 12, "input.raw");
  voxrig::ReadOptions opt;
  opt.raw = L;
  return voxrig::fuzz::guarded([&] {
    const voxrig::AnyGrid g = voxrig::read_volume(p, opt);
    (void)voxrig::segment(g, voxrig::SegmentRule::positive());
  });
}
