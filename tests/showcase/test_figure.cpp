// Figure sheets: one panel per value side by side under a title, the parameters checked before
// any work, an empty object refused.
#include <gtest/gtest.h>

#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/showcase/figure.hpp"

using namespace voxrig;

TEST(Figure, OnePanelPerValue) {
  const AnyGrid ball(fixtures::ball_mask(24, 8));
  FigureOptions one{.values = {2.0}, .panel = 64};
  FigureOptions three{.values = {0.5, 1.5, 2.0}, .panel = 64};
  const Image a = make_figure(ball, one), b = make_figure(ball, three);
  EXPECT_GE(a.width, 64);
  EXPECT_GE(b.width, 3 * 64);
  EXPECT_EQ(b.height, a.height);  // the panels stand side by side
  FigureOptions alpha{.kind = FigureKind::alpha, .values = {0.5, 1.0}, .panel = 64};
  EXPECT_GE(make_figure(ball, alpha).width, 2 * 64);
}

TEST(Figure, BadParametersAndEmptyObjectsAreRefused) {
  const AnyGrid ball(fixtures::ball_mask(24, 8));
  EXPECT_THROW(make_figure(ball, {.values = {}}), InvalidArgument);
  EXPECT_THROW(make_figure(ball, {.values = std::vector<double>(9, 1.0)}), InvalidArgument);
  EXPECT_THROW(make_figure(ball, {.values = {-1.0}}), InvalidArgument);
  EXPECT_THROW(make_figure(ball, {.values = {5.0}}), InvalidArgument);  // at or above 106/26
  EXPECT_THROW(make_figure(ball, {.kind = FigureKind::alpha, .values = {1.5}}), InvalidArgument);
  EXPECT_THROW(make_figure(ball, {.values = {2.0}, .panel = 10}), InvalidArgument);
  EXPECT_THROW(make_figure(AnyGrid(Mask(fixtures::dims(8, 8, 8), 0)), {.values = {2.0}, .panel = 64}), InvalidData);
}
