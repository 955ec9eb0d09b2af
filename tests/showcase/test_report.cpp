// The HTML report: one self-contained page (pictures as data URIs), the parameters and figures
// it states, and bad input refused.
#include <gtest/gtest.h>

#include <string>

#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/showcase/report.hpp"

using namespace voxrig;

namespace {
std::size_t occurrences(const std::string& s, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t at = s.find(what); at != std::string::npos; at = s.find(what, at + 1)) ++n;
  return n;
}
}  // namespace

TEST(Report, OneSelfContainedPageWithItsParametersAndPictures) {
  const Mask ball = fixtures::ball_mask(24, 8);
  const std::string html = make_report(AnyGrid(ball), "ball.nrrd", {.title = "a ball", .image = 96});
  EXPECT_EQ(html.rfind("<!DOCTYPE html>", 0), 0u);
  EXPECT_NE(html.find("<title>a ball"), std::string::npos);
  EXPECT_NE(html.find("ball.nrrd"), std::string::npos);
  EXPECT_NE(html.find("thinness 2"), std::string::npos);
  EXPECT_GE(occurrences(html, "data:image/png;base64,"), 2u);
  EXPECT_EQ(occurrences(html, "src=\"http"), 0u);  // nothing fetched
  EXPECT_NE(html.find(std::to_string(count_nonzero(ball))), std::string::npos);  // the object's voxels
  EXPECT_NE(html.find("<svg"), std::string::npos);  // the thinness sweep's chart
}

TEST(Report, BadParametersAndEmptyObjectsAreRefused) {
  const AnyGrid ball(fixtures::ball_mask(24, 8));
  ReportOptions tp;
  tp.skeleton.thinness = 4.5;
  EXPECT_THROW(make_report(ball, "b", tp), InvalidArgument);
  ReportOptions alpha;
  alpha.tree.alpha = 2;
  EXPECT_THROW(make_report(ball, "b", alpha), InvalidArgument);
  EXPECT_THROW(make_report(AnyGrid(Mask(fixtures::dims(8, 8, 8), 0)), "empty", {}), InvalidData);
}
