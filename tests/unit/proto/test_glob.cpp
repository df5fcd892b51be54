// Stream-selection globs (PROTOCOL.md "Stream selection").
#include <gtest/gtest.h>

#include "proto/messages/glob.hpp"

namespace gaitd::proto {
namespace {

TEST(Glob, Basics) {
  EXPECT_TRUE(glob_match("*", "mti-03700123/acc"));
  EXPECT_TRUE(glob_match("*", ""));
  EXPECT_TRUE(glob_match("mti-*", "mti-03700123/acc"));  // '*' crosses '/'
  EXPECT_TRUE(glob_match("shimmer3-*/accel_ln", "shimmer3-A1B2/accel_ln"));
  EXPECT_FALSE(glob_match("shimmer3-*/accel_ln", "shimmer3-A1B2/accel_wr"));
  EXPECT_TRUE(glob_match("*/acc", "mti-1/acc"));
  EXPECT_FALSE(glob_match("*/acc", "mti-1/accx"));
  EXPECT_TRUE(glob_match("a?c", "abc"));
  EXPECT_FALSE(glob_match("a?c", "ac"));
  EXPECT_TRUE(glob_match("a?c", "aΔc"));  // '?' is one character, not one byte
  EXPECT_TRUE(glob_match("*Δ", "xyΔ"));
  EXPECT_TRUE(glob_match("exact", "exact"));
  EXPECT_FALSE(glob_match("exact", "exactly"));
  EXPECT_FALSE(glob_match("exact", "exac"));
  EXPECT_TRUE(glob_match("a*b*c", "aXXbYYc"));
  EXPECT_TRUE(glob_match("a*b*c", "abc"));
  EXPECT_FALSE(glob_match("a*b*c", "aXXbYY"));
  EXPECT_TRUE(glob_match("**", "x"));
}

TEST(Glob, Sets) {
  EXPECT_TRUE(glob_match("mti-[0-9]*", "mti-03700123/acc"));
  EXPECT_FALSE(glob_match("mti-[!0-9]*", "mti-03700123/acc"));
  EXPECT_TRUE(glob_match("mti-[^a]*", "mti-0"));
  EXPECT_TRUE(glob_match("[abc]", "b"));
  EXPECT_FALSE(glob_match("[abc]", "d"));
  EXPECT_TRUE(glob_match("[]]", "]"));
  EXPECT_TRUE(glob_match("[!]]", "a"));
  EXPECT_FALSE(glob_match("[!]]", "]"));
  EXPECT_TRUE(glob_match("[a-]", "-"));
  EXPECT_TRUE(glob_match("[\\]]", "]"));
  EXPECT_FALSE(glob_match("[a]", "é"));
}

TEST(Glob, Escapes) {
  EXPECT_TRUE(glob_match("a\\*", "a*"));
  EXPECT_FALSE(glob_match("a\\*", "ab"));
  EXPECT_TRUE(glob_match("\\[x]", "[x]"));
}

TEST(Glob, Validation) {
  EXPECT_TRUE(validate_glob("shimmer3-*/accel_ln"));
  for (std::string bad : {std::string(""), std::string("a["), std::string("a\\"), std::string("a\x01"),
                          std::string("[é]"), std::string("\xC3"), std::string(kMaxGlobBytes + 1, 'a')}) {
    auto r = validate_glob(bad);
    EXPECT_FALSE(r) << bad;
    if (!r) {
      EXPECT_FALSE(r.error().message.empty());
    }
    EXPECT_FALSE(glob_match(bad, "a[")) << bad;  // an invalid pattern matches nothing
  }
}

TEST(Glob, PathologicalPatternsStayPolynomial) {
  // The classic exponential case for naive recursive matchers; the iterative matcher is O(n·m).
  const std::string pattern = "a*a*a*a*a*a*a*a*a*a*a*a*a*a*a*a*a*a*a*a*a*a*a*a*a*a*a*a*a*a*b";
  const std::string name(4000, 'a');
  EXPECT_FALSE(glob_match(pattern, name));
  EXPECT_TRUE(glob_match(pattern, name + "b"));
}

TEST(Glob, Selection) {
  EXPECT_TRUE(StreamSelection::all().matches("anything/at-all"));
  EXPECT_FALSE(StreamSelection().matches("x"));
  auto s = StreamSelection::from_globs({"mti-*", "*/accel_ln"});
  ASSERT_TRUE(s);
  EXPECT_TRUE(s->matches("mti-1/acc"));
  EXPECT_TRUE(s->matches("shimmer3-A/accel_ln"));
  EXPECT_FALSE(s->matches("shimmer3-A/accel_wr"));
  EXPECT_FALSE(StreamSelection::from_globs({}));
  EXPECT_FALSE(StreamSelection::from_globs({"ok", "bad["}));
  EXPECT_FALSE(StreamSelection::from_globs(std::vector<std::string>(kMaxGlobsPerSelection + 1, "a")));
}

}  // namespace
}  // namespace gaitd::proto
