#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "voxrig/core/atomic_file.hpp"
#include "voxrig/core/error.hpp"

using namespace voxrig;
namespace fs = std::filesystem;

namespace {
fs::path fresh_dir(const char* name) {
  const fs::path d = fs::temp_directory_path() / ("voxrig-test-" + std::string(name) + "-" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}
}  // namespace

TEST(AtomicOutput, NothingAppearsUntilCommit) {
  const fs::path d = fresh_dir("atomic");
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
  fs::remove_all(d);
}

TEST(AtomicOutput, AbandonedWriteLeavesNothing) {
  const fs::path d = fresh_dir("abandon");
  try {
    AtomicOutput out(d / "b.txt");
    std::ofstream(out.path()) << "half";
    throw std::runtime_error("writer failed");
  } catch (const std::runtime_error&) {
  }
  EXPECT_TRUE(fs::is_empty(d));
  fs::remove_all(d);
}

TEST(AtomicOutput, MissingFolderIsAnIoError) {
  EXPECT_THROW(AtomicOutput("/nonexistent-voxrig-folder/x.nrrd"), IoError);
  EXPECT_THROW(write_text_file("/nonexistent-voxrig-folder/x.txt", "x"), IoError);
}
