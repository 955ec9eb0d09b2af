// DICOM: names, and the element walk made before GDCM sees a file: an element claiming more
// bytes than the file holds, a typed attribute in the wrong representation and a file too short
// for an element are each one InvalidData naming the file (GDCM allocated or asserted on them).
// Real series, written by pydicom, are read in the scans test.
#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/io/dicom_io.hpp"
#include "voxrig/io/volume_io.hpp"

using namespace voxrig;
namespace fs = std::filesystem;

namespace {

// Explicit-VR little-endian element bytes.
void element(std::vector<std::uint8_t>& b, unsigned group, unsigned elem, const char vr[2], const std::string& value,
             std::uint32_t claimed = 0xFFFFFFFFu) {
  auto u16 = [&](unsigned v) { b.push_back(std::uint8_t(v)), b.push_back(std::uint8_t(v >> 8)); };
  u16(group), u16(elem);
  b.push_back(std::uint8_t(vr[0])), b.push_back(std::uint8_t(vr[1]));
  const std::uint32_t len = claimed != 0xFFFFFFFFu ? claimed : std::uint32_t(value.size());
  if (std::string(vr, 2) == "OB") {
    u16(0);
    for (int i = 0; i < 4; ++i) b.push_back(std::uint8_t(len >> (8 * i)));
  } else {
    u16(len);
  }
  b.insert(b.end(), value.begin(), value.end());
}

// A Part-10 file: preamble, "DICM", a meta group naming explicit VR little endian, then `body`.
std::vector<std::uint8_t> part10(const std::vector<std::uint8_t>& body) {
  std::vector<std::uint8_t> b(128, 0);
  for (char c : std::string("DICM")) b.push_back(std::uint8_t(c));
  element(b, 0x0002, 0x0010, "UI", std::string("1.2.840.10008.1.2.1") + '\0');
  b.insert(b.end(), body.begin(), body.end());
  return b;
}

fs::path write(const fixtures::TempDir& d, const std::string& name, const std::vector<std::uint8_t>& b) {
  const fs::path p = d / name;
  std::ofstream(p, std::ios::binary).write(reinterpret_cast<const char*>(b.data()), std::streamsize(b.size()));
  return p;
}

std::string refusal(const fs::path& p) {
  try {
    (void)read_dicom_file(p, {});
  } catch (const InvalidData& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(DicomIo, AnElementClaimingMoreThanTheFileIsRefusedNamingTheFile) {
  const fixtures::TempDir d("dicom");
  std::vector<std::uint8_t> body;
  element(body, 0x0010, 0x0010, "PN", "Doe^J");
  element(body, 0x0028, 0x0100, "US", std::string("\x08\x00", 2));  // Bits Allocated 8
  element(body, 0x7FE0, 0x0010, "OB", "abcd", 0x7FFFFFF0u);  // 2 GB of pixel data promised, 4 bytes given
  const fs::path p = write(d, "huge.dcm", part10(body));
  const std::string m = refusal(p);
  EXPECT_NE(m.find("claims"), std::string::npos) << m;
  EXPECT_NE(m.find(p.string()), std::string::npos) << m;  // the file's name, not the reader's link
}

TEST(DicomIo, ATypedAttributeInAnotherRepresentationIsRefused) {
  const fixtures::TempDir d("dicom_vr");
  std::vector<std::uint8_t> body;
  element(body, 0x0028, 0x0010, "UI", "512\0" /* Rows must be US */);
  const std::string m = refusal(write(d, "rows.dcm", part10(body)));
  EXPECT_NE(m.find("Rows (0028,0010) is stored as UI where DICOM says US"), std::string::npos) << m;
}

TEST(DicomIo, FilesTooShortForAnElementAreRefused) {
  const fixtures::TempDir d("dicom_short");
  EXPECT_NE(refusal(write(d, "five.dcm", {1, 2, 3, 4, 5})).find("too few for an element header"), std::string::npos);
  std::vector<std::uint8_t> cut(128, 0);
  for (char c : std::string("DICM\x02", 5)) cut.push_back(std::uint8_t(c));
  cut.push_back(0);
  EXPECT_NE(refusal(write(d, "cut.dcm", cut)).find("after the DICM marker"), std::string::npos);
}

TEST(DicomIo, MissingFilesAndEmptyFolders) {
  const fixtures::TempDir d("dicom_missing");
  EXPECT_THROW((void)read_dicom_file(d / "none.dcm", {}), IoError);
  fs::create_directories(d / "empty");
  EXPECT_TRUE(list_dicom_series(d / "empty").empty());
  EXPECT_THROW((void)read_dicom_series(d / "empty", {}), InvalidData);
}

TEST(DicomIo, NamesAreDicomByExtensionInAnyCase) {
  EXPECT_TRUE(is_dicom_path("a.dcm"));
  EXPECT_TRUE(is_dicom_path("/x/IMG.DICOM"));
  EXPECT_FALSE(is_dicom_path("a.dcm.txt"));
  EXPECT_FALSE(is_dicom_path("dcm"));
}
