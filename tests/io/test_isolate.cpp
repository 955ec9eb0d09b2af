// The reader process: a library's crash in the child becomes one typed error in the parent, a
// result comes back byte for byte, errors keep their types, and a stop request ends the child.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <new>
#include <string>
#include <thread>
#include <vector>

#include "io/isolate.hpp"
#include "testing.hpp"
#include "voxrig/io/dicom_io.hpp"
#include "voxrig/io/volume_io.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/core/memory.hpp"
#include "voxrig/core/progress.hpp"

using namespace voxrig;
using detail::ChildChannel;
using detail::ChildCrashed;
using detail::run_isolated;
namespace fs = std::filesystem;

namespace {

// No child of this process is left: neither running nor a zombie.
bool no_children_left() {
  int st = 0;
  return ::waitpid(-1, &st, WNOHANG) < 0 && errno == ECHILD;
}

TEST(Isolate, AResultComesBackByteForByte) {
  std::vector<std::uint32_t> big(3'000'000);  // 12 MB: more than any pipe holds
  for (std::size_t i = 0; i < big.size(); ++i) big[i] = std::uint32_t(i * 2654435761u);
  auto r = run_isolated("test", [&](ChildChannel& ch) {
    ch.put(std::uint64_t(big.size()));
    ch.write(big.data(), big.size() * 4);
    ch.put_string("end");
  });
  detail::ResultReader in(r);
  ASSERT_EQ(in.get<std::uint64_t>(), big.size());
  std::vector<std::uint32_t> back(big.size());
  in.read(back.data(), back.size() * 4);
  EXPECT_EQ(back, big);
  EXPECT_EQ(in.get_string(), "end");
  EXPECT_TRUE(in.done());
  EXPECT_THROW(in.get<char>(), InvalidData);
}

// A large stretch is copied straight out of the child; where the kernel refuses that, the child
// writes it to the memory file on request. Either way the bytes and their order are the same.
TEST(Isolate, LargeStretchesArePulledOrWrittenBack) {
  std::vector<std::uint16_t> big(5'000'000);
  for (std::size_t i = 0; i < big.size(); ++i) big[i] = std::uint16_t(i * 40503u);
  for (const char* mode : {"0", "1"}) {
    ::setenv("VOXRIG_ISOLATE_NO_PULL", mode, 1);
    auto r = run_isolated("test", [&](ChildChannel& ch) {
      ch.put_string("head");
      const auto& kept = ch.keep(big);  // a copy of the child's own, valid while it waits
      ch.write_large(kept.data(), kept.size() * 2);
      ch.put(std::uint32_t(7));
      ch.write_large(kept.data(), 6);
      ch.put_string("tail");
    });
    detail::ResultReader in(r);
    EXPECT_EQ(in.get_string(), "head") << mode;
    std::vector<std::uint16_t> back(big.size());
    in.read(back.data(), back.size() * 2);
    EXPECT_EQ(back, big) << mode;
    EXPECT_EQ(in.get<std::uint32_t>(), 7u);
    std::uint16_t three[3];
    in.read(three, 6);
    EXPECT_EQ(three[2], big[2]);
    EXPECT_EQ(in.get_string(), "tail");
    EXPECT_TRUE(in.done());
  }
  ::unsetenv("VOXRIG_ISOLATE_NO_PULL");
}

TEST(Isolate, TheChildIsReapedWithItsResult) {
  { auto r = run_isolated("test", [](ChildChannel& ch) { ch.put(1); }); }
  EXPECT_TRUE(no_children_left());
}

TEST(Isolate, AnEmptyResultIsEmpty) {
  auto r = run_isolated("test", [](ChildChannel&) {});
  EXPECT_EQ(r.size(), 0u);
}

TEST(Isolate, ErrorsKeepTheirTypeAndMessage) {
  auto expect = [](auto thrower, auto check) {
    try {
      (void)run_isolated("test", [&](ChildChannel&) { thrower(); });
      ADD_FAILURE() << "no error";
    } catch (...) {
      check();
    }
  };
  expect([] { throw InvalidData("bad data"); }, [] {
    try { throw; } catch (const InvalidData& e) { EXPECT_STREQ(e.what(), "bad data"); }
  });
  expect([] { throw InvalidArgument("bad flag"); }, [] {
    try { throw; } catch (const InvalidArgument& e) { EXPECT_STREQ(e.what(), "bad flag"); }
  });
  expect([] { throw IoError("no disk"); }, [] {
    try { throw; } catch (const IoError& e) { EXPECT_STREQ(e.what(), "no disk"); }
  });
  expect([] { throw OverBudget("needs 9 GiB"); }, [] {
    try { throw; } catch (const OverBudget& e) { EXPECT_STREQ(e.what(), "needs 9 GiB"); }
  });
  expect([] { throw Cancelled(); }, [] {
    try { throw; } catch (const Cancelled&) { SUCCEED(); }
  });
  expect([] { throw std::bad_alloc(); }, [] {
    try { throw; } catch (const std::bad_alloc&) { SUCCEED(); }
  });
  expect([] { throw std::runtime_error("odd"); }, [] {
    try { throw; } catch (const Error& e) { EXPECT_STREQ(e.what(), "odd"); }
  });
  EXPECT_TRUE(no_children_left());
}

TEST(Isolate, AnAbortBecomesAnErrorNamingTheFileBeingRead) {
  try {
    (void)run_isolated("GDCM", [](ChildChannel& ch) {
      ch.reading("reading its header", "/scans/a.dcm");
      ch.reading("reading its pixels", "/scans/b.dcm");
      std::abort();
    });
    FAIL() << "no error";
  } catch (const ChildCrashed& e) {
    EXPECT_EQ(e.signal(), SIGABRT);
    EXPECT_EQ(e.file(), "/scans/b.dcm");
    EXPECT_EQ(e.phase(), "reading its pixels");
    EXPECT_EQ(std::string(e.what()),
              "'/scans/b.dcm': GDCM crashed (SIGABRT, an assertion) while reading its pixels (corrupt data that "
              "voxrig's own checks let through)");
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos);
  }
  EXPECT_TRUE(no_children_left());
}

TEST(Isolate, AMemoryFaultAndAnEarlyExitAreErrorsToo) {
  try {
    (void)run_isolated("lib", [](ChildChannel&) { ::raise(SIGSEGV); });
    FAIL();
  } catch (const ChildCrashed& e) {
    EXPECT_EQ(e.signal(), SIGSEGV);
    EXPECT_NE(std::string(e.what()).find("SIGSEGV"), std::string::npos);
  }
  try {
    (void)run_isolated("lib", [](ChildChannel&) { ::_exit(5); });
    FAIL();
  } catch (const ChildCrashed& e) {
    EXPECT_EQ(e.signal(), 0);
    EXPECT_EQ(e.exit_status(), 5);
    EXPECT_NE(std::string(e.what()).find("exit status 5"), std::string::npos);
  }
}

TEST(Isolate, AStopRequestKillsTheChildAndCancels) {
  const auto t0 = std::chrono::steady_clock::now();
  std::thread stopper([] {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    request_stop();
  });
  EXPECT_THROW((void)run_isolated("lib", [](ChildChannel&) { ::sleep(30); }), Cancelled);
  stopper.join();
  clear_stop_request();
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(5));
  EXPECT_TRUE(no_children_left());
}

TEST(Isolate, TheChildsStderrIsSilent) {
  // An assert's text or a library's warning must not reach the user's terminal.
  ::unsetenv("VOXRIG_LIBRARY_STDERR");
  testing::internal::CaptureStderr();
  EXPECT_THROW((void)run_isolated("lib", [](ChildChannel&) {
                 std::fputs("a multi-line\nlibrary message\n", stderr);
                 std::fflush(stderr);
                 std::abort();
               }),
               ChildCrashed);
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "");
}

TEST(Isolate, InProcessWhenAskedErrorsPropagateAsTheyAre) {
  ::setenv("VOXRIG_ISOLATE", "0", 1);
  const pid_t me = ::getpid();
  pid_t seen = 0;
  auto r = run_isolated("lib", [&](ChildChannel& ch) {
    seen = ::getpid();
    ch.put(42);
  });
  EXPECT_EQ(seen, me);
  detail::ResultReader in(r);
  EXPECT_EQ(in.get<int>(), 42);
  EXPECT_THROW((void)run_isolated("lib", [](ChildChannel&) { throw InvalidArgument("x"); }), InvalidArgument);
  ::unsetenv("VOXRIG_ISOLATE");
}

// GDCM asserted (PixmapReader: a Recognition Code that is not ACR-NEMA's, in a file without a
// SOP class; found by fuzzing GDCM in process) while scanning a folder, and the assert ended
// voxrig. Now GDCM runs in the reader process, the crash is traced to the file that causes it,
// and the valid slices beside it change nothing.
TEST(DicomReaderProcess, GdcmAssertWhileScanningAFolderEndedTheProcess) {
  const fixtures::TempDir dir("gdcm-crash");
  const fs::path src(VOXRIG_SOURCE_DIR);
  fs::copy_file(src / "fuzz/corpus/fuzz_dicom/slice0.dcm", dir / "a.dcm");
  fs::copy_file(src / "fuzz/corpus/fuzz_dicom/slice1.dcm", dir / "b.dcm");
  fs::copy_file(src / "tests/catalogue/found/dicom_acr_nema_recognition_code.dcm", dir / "m.dcm");
  fs::copy_file(src / "fuzz/corpus/fuzz_dicom/slice1.dcm", dir / "z.dcm");
  const std::string bad = (dir / "m.dcm").string();
  for (int pass = 0; pass < 2; ++pass) {
    try {
      if (pass == 0) (void)list_dicom_series(dir);
      else (void)read_volume(dir);
      ADD_FAILURE() << "read without an error";
    } catch (const InvalidData& e) {
      EXPECT_EQ(std::string(e.what()), "'" + bad + "': GDCM crashed (SIGABRT, an assertion) while scanning it for DICOM "
                                       "series (corrupt data that voxrig's own checks let through)");
    }
  }
  // The folder of valid slices alone reads.
  fs::remove(dir / "m.dcm");
  EXPECT_EQ(list_dicom_series(dir).size(), 1u);
  EXPECT_TRUE(no_children_left());
  // The links made to find the file are gone.
  for (const auto& e : fs::directory_iterator(fs::temp_directory_path())) {
    const std::string name = e.path().filename().string();
    EXPECT_FALSE(name.size() == 19 && name.rfind("voxrig-dicom-", 0) == 0) << e.path();
  }
}

}  // namespace

