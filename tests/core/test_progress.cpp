// The progress and cancel hook: cancel() and the process-wide stop request make check() throw
// Cancelled; updates reach the hook from every thread.
#include <gtest/gtest.h>

#include <atomic>
#include <string>
#include <thread>
#include <vector>

#include "voxrig/core/error.hpp"
#include "voxrig/core/progress.hpp"

using namespace voxrig;

namespace {
struct Counting : Progress {
  std::atomic<int> updates{0};
  std::atomic<double> last{-1};
  void update(std::string_view, double f) override {
    ++updates;
    last = f;
  }
};
}  // namespace

TEST(Progress, CancelMakesCheckThrow) {
  Counting p;
  EXPECT_FALSE(p.cancelled());
  EXPECT_NO_THROW(p.check());
  p.cancel();
  EXPECT_TRUE(p.cancelled());
  EXPECT_THROW(p.check(), Cancelled);
}

TEST(Progress, AStopRequestCancelsEveryHookUntilWithdrawn) {
  Counting p;
  request_stop();
  EXPECT_TRUE(stop_requested());
  EXPECT_TRUE(p.cancelled());
  EXPECT_THROW(null_progress().check(), Cancelled);
  clear_stop_request();
  EXPECT_FALSE(stop_requested());
  EXPECT_NO_THROW(p.check());
  EXPECT_NO_THROW(null_progress().check());
}

TEST(Progress, UpdatesFromManyThreadsAllArrive) {
  Counting p;
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&p] {
      for (int i = 0; i < 1000; ++i) p.update("work", 0.5);
    });
  for (auto& t : threads) t.join();
  EXPECT_EQ(p.updates.load(), 4000);
  EXPECT_EQ(p.last.load(), 0.5);
  null_progress().update("ignored", 1.0);  // the null hook takes anything
}
