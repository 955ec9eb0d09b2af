// The Blender add-on's zip, read back by a small independent zip reader: every file the add-on
// lists, the module folder it records, the same bytes each time, and bad requests refused.
// Blender itself installs and runs it in the add-on test.
#include <gtest/gtest.h>
#include <zlib.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/interchange/blender_addon.hpp"

using namespace voxrig;
namespace fs = std::filesystem;

namespace {

std::string bytes_of(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

std::uint32_t u32(const std::string& b, std::size_t at) {
  std::uint32_t v;
  std::memcpy(&v, b.data() + at, 4);
  return v;
}
std::uint16_t u16(const std::string& b, std::size_t at) {
  std::uint16_t v;
  std::memcpy(&v, b.data() + at, 2);
  return v;
}

// name -> contents, from the zip's local file headers (stored or deflated).
std::map<std::string, std::string> unzip(const std::string& z) {
  std::map<std::string, std::string> files;
  std::size_t at = 0;
  while (at + 30 <= z.size() && u32(z, at) == 0x04034b50u) {
    const unsigned method = u16(z, at + 8);
    const std::uint32_t packed = u32(z, at + 18), size = u32(z, at + 22);
    const unsigned name_len = u16(z, at + 26), extra = u16(z, at + 28);
    const std::string name = z.substr(at + 30, name_len);
    const std::string data = z.substr(at + 30 + name_len + extra, packed);
    std::string out(size, '\0');
    if (method == 0) {
      out = data;
    } else {
      EXPECT_EQ(method, 8u) << name;
      z_stream s{};
      inflateInit2(&s, -15);
      s.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
      s.avail_in = uInt(data.size());
      s.next_out = reinterpret_cast<Bytef*>(out.data());
      s.avail_out = uInt(out.size());
      EXPECT_EQ(inflate(&s, Z_FINISH), Z_STREAM_END) << name;
      inflateEnd(&s);
      EXPECT_EQ(crc32(0, reinterpret_cast<const Bytef*>(out.data()), uInt(out.size())), u32(z, at + 14)) << name;
    }
    files[name] = out;
    at += 30 + name_len + extra + packed;
  }
  return files;
}

}  // namespace

TEST(BlenderAddon, ZipHoldsEveryListedFileAndTheModuleFolder) {
  const fixtures::TempDir d("addon");
  fs::create_directories(d / "site" / "voxrig");
  std::ofstream(d / "site" / "voxrig" / "__init__.py") << "# voxrig\n";
  write_blender_addon(d / "a.zip", {.module_dir = d / "site"});
  const auto files = unzip(bytes_of(d / "a.zip"));
  ASSERT_EQ(files.size(), blender_addon_files().size());
  for (const std::string& f : blender_addon_files()) EXPECT_TRUE(files.count(f)) << f;
  ASSERT_TRUE(files.count("voxrig_blender/__init__.py"));
  EXPECT_NE(files.at("voxrig_blender/__init__.py").find("bl_info"), std::string::npos);
  const std::string& recorded = files.at("voxrig_blender/module_dir.py");
  EXPECT_NE(recorded.find("MODULE_DIR = "), std::string::npos);
  EXPECT_NE(recorded.find((d / "site").string()), std::string::npos) << recorded;
}

TEST(BlenderAddon, TheSameBytesEveryTimeAndNoFolderRecordedWhenNoneIsGiven) {
  const fixtures::TempDir d("addon_same");
  write_blender_addon(d / "a.zip");
  write_blender_addon(d / "b.zip");
  EXPECT_EQ(bytes_of(d / "a.zip"), bytes_of(d / "b.zip"));
  const auto files = unzip(bytes_of(d / "a.zip"));
  EXPECT_NE(files.at("voxrig_blender/module_dir.py").find("MODULE_DIR = None"), std::string::npos);
}

TEST(BlenderAddon, AFolderWithoutTheModuleAndAnUnwritablePathAreRefused) {
  const fixtures::TempDir d("addon_bad");
  EXPECT_THROW(write_blender_addon(d / "a.zip", {.module_dir = d.path()}), InvalidArgument);
  EXPECT_FALSE(fs::exists(d / "a.zip"));
  EXPECT_THROW(write_blender_addon(d / "no" / "such" / "a.zip"), IoError);
}
