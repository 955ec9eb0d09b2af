// Counts with their nouns and numbers without "-0": what messages print ("figure" said "1 voxels",
// "info" printed -0 in direction cosines).
#include <gtest/gtest.h>

#include <sstream>

#include "voxrig/core/text.hpp"

using namespace voxrig;

TEST(Text, OneVoxelIsSingular) {
  EXPECT_EQ(counted(1, "voxel"), "1 voxel");
  EXPECT_EQ(counted(0, "voxel"), "0 voxels");
  EXPECT_EQ(counted(54422, "voxel"), "54422 voxels");
  EXPECT_EQ(counted(1, "branch", "branches"), "1 branch");
  EXPECT_EQ(counted(3, "branch", "branches"), "3 branches");
}

TEST(Text, NegativeZeroPrintsAsZero) {
  std::ostringstream s;
  s << no_negative_zero(-0.0) << " " << no_negative_zero(-1.5) << " " << no_negative_zero(0.25);
  EXPECT_EQ(s.str(), "0 -1.5 0.25");
}

TEST(Text, Base64OfEveryPaddingLength) {
  // RFC 4648's test vectors.
  auto b64 = [](std::string s) { return base64(std::vector<std::uint8_t>(s.begin(), s.end())); };
  EXPECT_EQ(b64(""), "");
  EXPECT_EQ(b64("f"), "Zg==");
  EXPECT_EQ(b64("fo"), "Zm8=");
  EXPECT_EQ(b64("foo"), "Zm9v");
  EXPECT_EQ(b64("foobar"), "Zm9vYmFy");
  EXPECT_EQ(base64({0xff, 0xfe, 0x00}), "//4A");
}
