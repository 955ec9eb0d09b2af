// Counts with their nouns and numbers without "-0": what messages print ("figure" said "1 voxels",
// "info" printed -0 in direction cosines).
#include <gtest/gtest.h>

#include <cstdlib>
#include <sstream>

#include "voxrig/core/segment.hpp"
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

// voxrig info printed a uint32 label map's labels as floats: "1.36144e+07 (1993 voxels)".
TEST(Text, LargeIntegerLabelsPrintAsIntegers) {
  EXPECT_EQ(value_text(13614400.0), "13614400");
  EXPECT_EQ(value_text(4294967295.0), "4294967295");
  EXPECT_EQ(value_text(-32768.0), "-32768");
  EXPECT_EQ(value_text(0.0), "0");
  EXPECT_EQ(value_text(2.5), "2.5");
  EXPECT_EQ(value_text(0.1), "0.1");
  EXPECT_EQ(std::strtod(value_text(1.0 / 3).c_str(), nullptr), 1.0 / 3);
  EXPECT_EQ(describe_labels({{13614400.0, 1993}, {13614401.0, 7}}), "2 labels from 13614400 to 13614401: 13614400, 13614401");
}
