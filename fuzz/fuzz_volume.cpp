// One harness per volume format: FUZZ_EXT names the file extension the input is saved under
// (.nrrd, .mha, .nii, .nii.gz, .vdb, .tif), so every reader voxrig owns or wraps is driven
// through read_volume exactly as the CLI drives it.
#include "fuzz_common.hpp"
#include "voxrig/io/volume_io.hpp"

#ifndef FUZZ_EXT
#error "define FUZZ_EXT"
#endif

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto p = voxrig::fuzz::write_input(data, size, std::string("input") + FUZZ_EXT);
  return voxrig::fuzz::guarded([&] {
    const voxrig::AnyGrid g = voxrig::read_volume(p);
    (void)voxrig::value_range(g);
  });
}
