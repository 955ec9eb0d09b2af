// DICOM: the input is one file of a series folder, read as the series (GDCM underneath).
// GDCM runs in a reader process, as it does for every user, so a crash inside it is an error
// here and the run goes on: this fuzzes voxrig's own walk and the isolation. To fuzz GDCM
// itself (and find what the walk should refuse before GDCM sees it), run with VOXRIG_ISOLATE=0.
#include "fuzz_common.hpp"
#include "voxrig/io/dicom_io.hpp"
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
