#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <unordered_set>

#include "kaboum/common/check.h"
#include "kaboum/common/clock.h"
#include "kaboum/common/expected.h"
#include "kaboum/common/hash.h"

namespace kaboum {
namespace {

// A failed KABOUM_DEMAND throws InternalError naming the condition and the file.
TEST(Check, DemandThrowsWithLocation) {
  try {
    KABOUM_DEMAND_MSG(1 + 1 == 3, "value " << 42);
    FAIL() << "no throw";
  } catch (const InternalError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("1 + 1 == 3"), std::string::npos);
    EXPECT_NE(what.find("common_test.cc"), std::string::npos);
    EXPECT_NE(what.find("value 42"), std::string::npos);
  }
  EXPECT_NO_THROW(KABOUM_DEMAND(2 > 1));
}

// ParseError renders as file:line:column: error: message.
TEST(Error, ParseErrorFormat) {
  const ParseError e({"d.kab", 3, 14}, "expected ')'");
  EXPECT_STREQ(e.what(), "d.kab:3:14: error: expected ')'");
  EXPECT_EQ(e.where().line, 3u);
}

TEST(SecondsSince, IsMonotonicAndNonNegative) {
  const auto t0 = SteadyClock::now();
  const double a = SecondsSince(t0);
  const double b = SecondsSince(t0);
  EXPECT_GE(a, 0.0);
  EXPECT_GE(b, a);
}

// Expected holds a value or an error; reading the wrong side is a checked bug.
TEST(Expected, ValueOrError) {
  Expected<int, std::string> ok = 5;
  Expected<int, std::string> bad = MakeUnexpected(std::string("no plan"));
  EXPECT_TRUE(ok.has_value());
  EXPECT_EQ(*ok, 5);
  EXPECT_FALSE(bad);
  EXPECT_EQ(bad.error(), "no plan");
  EXPECT_THROW(bad.value(), InternalError);
}

// The content hash is FNV-1a 64: stable across runs (cache keys depend on it).
TEST(ContentHasher, KnownDigest) {
  EXPECT_EQ(ContentHasher{}.Add("").hex(), "cbf29ce484222325");
  EXPECT_EQ(ContentHasher{}.Add("a").hex(), "af63dc4c8601ec8c");
}

}  // namespace
}  // namespace kaboum
