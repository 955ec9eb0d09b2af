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
