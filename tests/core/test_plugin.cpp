// Backends loaded on first use: a table comes back once and stays the same, the load is recorded,
// and a missing library or entry is an IoError that names it.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <thread>
#include <vector>

#include "voxrig/core/error.hpp"
#include "voxrig/core/plugin.hpp"

using namespace voxrig;

TEST(Plugin, TableIsLoadedOnceAndRecorded) {
  const void* a = backend_table("itk_nrrd", "itk_io");
  ASSERT_NE(a, nullptr);
  EXPECT_EQ(backend_table("itk_nrrd", "itk_io"), a);
  const auto names = loaded_backends();
  EXPECT_EQ(std::count(names.begin(), names.end(), "itk_nrrd"), 1);
}

TEST(Plugin, ConcurrentFirstLoadsGiveOneTable) {
  std::vector<const void*> got(8, nullptr);
  std::vector<std::thread> threads;
  for (std::size_t i = 0; i < got.size(); ++i) threads.emplace_back([&, i] { got[i] = backend_table("openvdb", "openvdb_io"); });
  for (auto& t : threads) t.join();
  for (const void* p : got) EXPECT_EQ(p, got[0]);
  const auto names = loaded_backends();
  EXPECT_EQ(std::count(names.begin(), names.end(), "openvdb"), 1);
}

TEST(Plugin, MissingLibraryOrEntryIsAnIoErrorNamingIt) {
  try {
    (void)backend_table("no_such_backend", "x");
    FAIL() << "no error";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("libvoxrig_no_such_backend.so"), std::string::npos) << e.what();
  }
  try {
    (void)backend_table("itk_nrrd", "no_such_entry");
    FAIL() << "no error";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("voxrig_no_such_entry"), std::string::npos) << e.what();
  }
}
