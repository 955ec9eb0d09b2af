// DICOM: the input is one file of a series folder, read as the series (GDCM underneath).
#include "fuzz_common.hpp"
#include "voxrig/io/volume_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto dir = voxrig::fuzz::workdir() / "series";
  std::filesystem::create_directories(dir);
  const auto p = voxrig::fuzz::write_input(data, size, "series/slice.dcm");
  return voxrig::fuzz::guarded([&] {
    (void)voxrig::list_dicom_series(dir);
    const voxrig::AnyGrid g = voxrig::read_volume(dir);
    (void)voxrig::value_range(g);
  });
}
