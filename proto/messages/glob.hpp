#pragma once
// Stream selections (PROTOCOL.md "Stream selection"): shell-style globs matched against stream
// names such as "mti-03700123/acc" or "shimmer3-A1B2/accel_ln".
//
//   *      any run of characters, possibly empty, including '/' (so "mti-*" selects every stream
//          of every Xsens device)
//   ?      exactly one character (one UTF-8 code point)
//   [abc]  one character of the set; ranges [a-z]; [!abc] or [^abc] negates; sets hold ASCII only
//   \x     the character x literally
//
// Matching is iterative and needs no allocation; its cost is at most O(|pattern|·|name|), so a
// hostile pattern cannot make it hang.
#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "core/expected.hpp"

namespace gaitd::proto {

inline constexpr std::size_t kMaxGlobBytes = 256;
inline constexpr std::size_t kMaxGlobsPerSelection = 32;

// Checks a pattern: at most kMaxGlobBytes, valid UTF-8, no control characters, every '[' closed,
// sets ASCII only, no trailing lone '\'. The message says what is wrong.
Expected<void> validate_glob(std::string_view pattern);

// Whether `name` matches `pattern`. A pattern that fails validate_glob matches nothing.
bool glob_match(std::string_view pattern, std::string_view name);

// A set of globs; a stream is selected if any of them matches. Empty = nothing selected.
class StreamSelection {
 public:
  StreamSelection() = default;
  // Every stream ("*").
  static StreamSelection all();
  // Validates every pattern (see validate_glob) and their count (1..kMaxGlobsPerSelection).
  static Expected<StreamSelection> from_globs(std::vector<std::string> globs);

  bool matches(std::string_view stream) const;
  const std::vector<std::string>& globs() const { return globs_; }
  bool operator==(const StreamSelection&) const = default;

 private:
  explicit StreamSelection(std::vector<std::string> globs) : globs_(std::move(globs)) {}
  std::vector<std::string> globs_;
};

}  // namespace gaitd::proto
