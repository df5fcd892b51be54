// Capture file names: the template, the sanitising of client-given names (CAPTURE.md "File names").
#include <gtest/gtest.h>

#include "core/clock.hpp"
#include "proto/capture/naming.hpp"
#include "proto/capture/writer.hpp"
#include "tests/unit/proto/capture_test_util.hpp"

namespace gaitd::proto::capture {
namespace {

TEST(Naming, SanitizeKeepsSafeNames) {
  EXPECT_EQ(sanitize_name("subject01"), "subject01");
  EXPECT_EQ(sanitize_name("S01_walk-2.trial"), "S01_walk-2.trial");
}

TEST(Naming, SanitizeCannotEscapeTheDirectory) {
  struct Case {
    const char* in;
    const char* out;
  };
  for (const Case& c : {Case{"../../etc/x", "etc_x"}, Case{"/abs", "abs"}, Case{"a/b", "a_b"}, Case{"..", "capture"},
                        Case{".", "capture"}, Case{"", "capture"}, Case{"...hidden", "hidden"}, Case{"-rf", "rf"},
                        Case{"a\\b", "a_b"}, Case{"a b\tc\nd", "a_b_c_d"},
                        Case{"x\x01\x7f"
                             "y",
                             "x_y"},
                        Case{"a....b", "a.b"}, Case{"Δx", "x"}, Case{"name.", "name"}, Case{"~/.ssh/id", "ssh_id"},
                        Case{"a\0b", "a"}}) {
    const std::string out = sanitize_name(c.in);
    EXPECT_EQ(out, c.out) << c.in;
    EXPECT_TRUE(is_safe_file_name(out + ".gaitcap")) << out;
  }
  EXPECT_EQ(sanitize_name(std::string("a\0b", 3)), "a_b");
  const std::string longest = sanitize_name(std::string(10000, 'n'));
  EXPECT_EQ(longest.size(), kMaxNameBytes);
  const std::string mixed = sanitize_name(std::string(5000, '/') + "tail");
  EXPECT_EQ(mixed, "tail");
}

TEST(Naming, SanitizeNeverProducesUnsafeNames) {
  std::mt19937 rng(5);
  for (int i = 0; i < 20000; ++i) {
    std::string in(rng() % 100, '\0');
    for (char& c : in) c = static_cast<char>(rng() % 4 == 0 ? "./\\_-"[rng() % 5] : rng() & 0xFF);
    const std::string out = sanitize_name(in);
    ASSERT_FALSE(out.empty());
    ASSERT_LE(out.size(), kMaxNameBytes);
    ASSERT_TRUE(is_safe_file_name(out)) << out;
    ASSERT_NE(out, ".");
    ASSERT_NE(out, "..");
    ASSERT_EQ(out.find('/'), std::string::npos);
  }
}

TEST(Naming, Template) {
  const NameFields f{"my trial/1", WallTime(std::chrono::milliseconds(1714566896789)), "lab-pc.local"};
  EXPECT_EQ(*expand_template(kDefaultTemplate, f), "my_trial_1-20240501T123456Z");
  EXPECT_EQ(*expand_template("{host}_{date}_{time}_{name}", f), "lab-pc.local_20240501_123456_my_trial_1");
  EXPECT_EQ(*expand_template("{name}", NameFields{"", {}, ""}), "capture");
  EXPECT_EQ(*expand_template("../{name}", f), "my_trial_1");
  EXPECT_FALSE(expand_template("{nme}", f));
  EXPECT_FALSE(validate_template("{name"));
  EXPECT_FALSE(validate_template(""));
  EXPECT_TRUE(validate_template("gait-{date}"));
  const auto unknown = validate_template("{user}-{name}");
  ASSERT_FALSE(unknown);
  EXPECT_NE(unknown.error().message.find("{user}"), std::string::npos);
  NameFields huge = f;
  huge.host = std::string(1000, 'h');
  EXPECT_LE(expand_template("{host}{host}{host}{host}{name}", huge)->size(), kMaxBaseNameBytes);
}

TEST(Naming, ContinuationNames) {
  EXPECT_EQ(capture_file_name("s01", 0), "s01.gaitcap");
  EXPECT_EQ(capture_file_name("s01", 1), "s01.001.gaitcap");
  EXPECT_EQ(capture_file_name("s01", 1234), "s01.1234.gaitcap");
  EXPECT_TRUE(is_safe_file_name("s01.001.gaitcap"));
  for (const char* bad : {"", "../x.gaitcap", "a/b.gaitcap", ".hidden", "a..b", "x y"})
    EXPECT_FALSE(is_safe_file_name(bad)) << bad;
}

TEST(Naming, WriterStaysInItsDirectoryWhateverTheBaseName) {
  testing::TempDir dir;
  const auto inner = dir.path() / "captures";
  std::filesystem::create_directory(inner);
  core::ManualClock clock;
  for (const char* base : {"../../etc/x", "/abs", "a/b", "..", ""}) {
    WriterOptions o;
    o.directory = inner;
    o.base_name = base;
    auto w = CaptureWriter::create(o, CaptureMetadata{}, clock);
    ASSERT_TRUE(w) << base << ": " << w.error().message;
    EXPECT_EQ((*w)->stats().file.parent_path(), inner) << base;
    ASSERT_TRUE((*w)->close());
  }
  std::size_t outside = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir.path()))
    if (e.path() != inner) ++outside;
  EXPECT_EQ(outside, 0u);
}

}  // namespace
}  // namespace gaitd::proto::capture
