// The typed errors: one base, the kinds the CLI maps to exit statuses, and their messages.
#include <gtest/gtest.h>

#include <string>

#include "voxrig/core/error.hpp"
#include "voxrig/core/memory.hpp"

using namespace voxrig;

namespace {
template <class E>
std::string caught_as_base(const E& e) {
  try {
    throw e;
  } catch (const Error& base) {
    return base.what();
  }
  return {};
}
}  // namespace

TEST(Error, EveryKindIsAnErrorWithItsMessage) {
  EXPECT_EQ(caught_as_base(InvalidArgument("bad flag")), "bad flag");
  EXPECT_EQ(caught_as_base(InvalidData("bad file")), "bad file");
  EXPECT_EQ(caught_as_base(IoError("cannot open")), "cannot open");
  EXPECT_EQ(caught_as_base(Cancelled()), "cancelled");
}

TEST(Error, KindsAreDistinct) {
  // An OverBudget refusal is bad data to the CLI (exit 3), not an argument error.
  EXPECT_THROW(throw OverBudget("too big"), InvalidData);
  bool as_argument = false;
  try {
    throw InvalidData("x");
  } catch (const InvalidArgument&) {
    as_argument = true;
  } catch (const InvalidData&) {
  }
  EXPECT_FALSE(as_argument);
  EXPECT_FALSE((std::is_base_of_v<IoError, Cancelled>));
  EXPECT_TRUE((std::is_base_of_v<std::runtime_error, Error>));
}
