// Stage timings: stages in the order first met, repeated stages summed, the JSON summary, and
// timed() with and without a Timings.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "voxrig/core/timings.hpp"

using namespace voxrig;

TEST(Timings, StagesKeepTheirOrderAndRepeatsAreSummed) {
  Timings t;
  t.add("read", 0.25);
  t.add("distance", 1.0);
  t.add("read", 0.5);
  ASSERT_EQ(t.items().size(), 2u);
  EXPECT_EQ(t.items()[0].first, "read");
  EXPECT_EQ(t.get("read"), 0.75);
  EXPECT_EQ(t.get("absent"), 0.0);
  EXPECT_EQ(t.total(), 1.75);
  const nlohmann::json j = t.to_json();
  EXPECT_EQ(j["distance"], 1.0);
  EXPECT_EQ(j["total"], 1.75);
}

TEST(Timings, TimeReturnsTheResultAndRecordsTheStage) {
  Timings t;
  EXPECT_EQ(t.time("sum", [] { return 2 + 3; }), 5);
  int calls = 0;
  t.time("void", [&] { ++calls; });
  EXPECT_EQ(calls, 1);
  ASSERT_EQ(t.items().size(), 2u);
  EXPECT_GE(t.get("sum"), 0.0);
  EXPECT_EQ(timed(&t, "again", [] { return std::string("x"); }), "x");
  EXPECT_EQ(t.items().size(), 3u);
  EXPECT_EQ(timed(nullptr, "untimed", [] { return 7; }), 7);  // no Timings: just the call
}
