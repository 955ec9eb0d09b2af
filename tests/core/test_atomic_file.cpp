#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "testing.hpp"
#include "voxrig/core/atomic_file.hpp"
#include "voxrig/core/error.hpp"

using namespace voxrig;
namespace fs = std::filesystem;

TEST(AtomicOutput, NothingAppearsUntilCommit) {
  const fixtures::TempDir d("atomic");
  {
    AtomicOutput out(d / "a.txt");
    std::ofstream(out.path()) << "hello";
    std::ofstream(out.staging() / "a.raw") << "side";
    EXPECT_FALSE(fs::exists(d / "a.txt"));
    out.commit();
  }
  EXPECT_TRUE(fs::exists(d / "a.txt"));
  EXPECT_TRUE(fs::exists(d / "a.raw"));
  // Only the two files: the staging folder is gone.
  EXPECT_EQ(std::distance(fs::directory_iterator(d), fs::directory_iterator()), 2);
}

TEST(AtomicOutput, AbandonedWriteLeavesNothing) {
  const fixtures::TempDir d("abandon");
  try {
    AtomicOutput out(d / "b.txt");
    std::ofstream(out.path()) << "half";
    throw std::runtime_error("writer failed");
  } catch (const std::runtime_error&) {
  }
  EXPECT_TRUE(fs::is_empty(d));
}

TEST(AtomicOutput, MissingFolderIsAnIoError) {
  EXPECT_THROW(AtomicOutput("/nonexistent-voxrig-folder/x.nrrd"), IoError);
  EXPECT_THROW(write_text_file("/nonexistent-voxrig-folder/x.txt", "x"), IoError);
}

TEST(AtomicOutput, AProtectedInputIsNeverReplacedNotEvenThroughALink) {
  // `voxrig convert a.nrrd -o a.nrrd` (or -o a link to it) replaced the input it was reading.
  const fixtures::TempDir dir("protect");
  const fs::path in = dir / "in.nrrd", link = dir / "link.nrrd", hard = dir / "hard.nrrd", other = dir / "other.nrrd";
  write_text_file(in, "before protection: allowed");  // (a rename: a new file)
  fs::create_symlink(in, link);
  fs::create_hard_link(in, hard);
  enable_input_protection();
  protect_input(in);
  EXPECT_THROW(AtomicOutput{in}, InvalidArgument);
  EXPECT_THROW(AtomicOutput{link}, InvalidArgument);
  EXPECT_THROW(AtomicOutput{hard}, InvalidArgument);
  EXPECT_THROW(write_text_file(dir / "." / "in.nrrd", "x"), InvalidArgument);
  EXPECT_NO_THROW(write_text_file(other, "another file is fine"));
  std::ifstream f(in);
  std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  EXPECT_EQ(text, "before protection: allowed");
}
