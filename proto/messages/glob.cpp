#include "proto/messages/glob.hpp"

#include "proto/messages/json_writer.hpp"

namespace gaitd::proto {
namespace {

bool is_continuation(unsigned char c) {
  return (c & 0xC0) == 0x80;
}

// Position just past the character (code point) that starts at s[i].
std::size_t next_char(std::string_view s, std::size_t i) {
  ++i;
  while (i < s.size() && is_continuation(static_cast<unsigned char>(s[i]))) ++i;
  return i;
}

// End of the set that starts at pattern[open] == '[' (one past its ']'), or npos if unclosed.
// A ']' right after '[' or '[!' is a member, as in POSIX shells.
std::size_t set_end(std::string_view pattern, std::size_t open) {
  std::size_t i = open + 1;
  if (i < pattern.size() && (pattern[i] == '!' || pattern[i] == '^')) ++i;
  if (i < pattern.size() && pattern[i] == ']') ++i;
  for (; i < pattern.size(); ++i) {
    if (pattern[i] == '\\') {
      ++i;
      continue;
    }
    if (pattern[i] == ']') return i + 1;
  }
  return std::string_view::npos;
}

// Whether byte c is in the set pattern[open, end).
bool set_contains(std::string_view pattern, std::size_t open, std::size_t end, unsigned char c) {
  std::size_t i = open + 1;
  bool negate = false;
  if (pattern[i] == '!' || pattern[i] == '^') {
    negate = true;
    ++i;
  }
  bool found = false;
  bool first = true;
  const std::size_t last = end - 1;  // the closing ']'
  while (i < last) {
    if (pattern[i] == ']' && !first) break;
    first = false;
    unsigned char lo = static_cast<unsigned char>(pattern[i]);
    if (lo == '\\' && i + 1 < last) lo = static_cast<unsigned char>(pattern[++i]);
    ++i;
    unsigned char hi = lo;
    if (i + 1 < last && pattern[i] == '-') {
      hi = static_cast<unsigned char>(pattern[i + 1]);
      if (hi == '\\' && i + 2 < last) {
        hi = static_cast<unsigned char>(pattern[i + 2]);
        ++i;
      }
      i += 2;
    }
    if (c >= lo && c <= hi) found = true;
  }
  return found != negate;
}

// Matches one pattern element at pattern[p] against the character at name[n]. On success sets
// p_next and n_next past what was consumed.
bool match_one(std::string_view pattern, std::size_t p, std::string_view name, std::size_t n, std::size_t& p_next,
               std::size_t& n_next) {
  if (n >= name.size()) return false;
  const char pc = pattern[p];
  if (pc == '?') {
    p_next = p + 1;
    n_next = next_char(name, n);
    return true;
  }
  if (pc == '[') {
    const std::size_t end = set_end(pattern, p);
    const unsigned char c = static_cast<unsigned char>(name[n]);
    if (end == std::string_view::npos || c >= 0x80 || !set_contains(pattern, p, end, c)) return false;
    p_next = end;
    n_next = n + 1;
    return true;
  }
  std::size_t lit = p;
  if (pc == '\\') ++lit;
  if (lit >= pattern.size() || pattern[lit] != name[n]) return false;
  p_next = lit + 1;
  n_next = n + 1;
  return true;
}

}  // namespace

Expected<void> validate_glob(std::string_view pattern) {
  if (pattern.empty()) return make_error(Errc::kInvalidArgument, "empty pattern");
  if (pattern.size() > kMaxGlobBytes)
    return make_error(Errc::kInvalidArgument, "pattern longer than " + std::to_string(kMaxGlobBytes) + " bytes");
  if (!is_valid_utf8(pattern)) return make_error(Errc::kInvalidArgument, "pattern is not valid UTF-8");
  for (std::size_t i = 0; i < pattern.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(pattern[i]);
    if (c < 0x20 || c == 0x7F)
      return make_error(Errc::kInvalidArgument, "control character in pattern at byte " + std::to_string(i));
    if (c == '\\') {
      if (i + 1 == pattern.size()) return make_error(Errc::kInvalidArgument, "pattern ends with a lone '\\'");
      ++i;
      continue;
    }
    if (c == '[') {
      const std::size_t end = set_end(pattern, i);
      if (end == std::string_view::npos)
        return make_error(Errc::kInvalidArgument, "unclosed '[' at byte " + std::to_string(i));
      for (std::size_t k = i; k < end; ++k)
        if (static_cast<unsigned char>(pattern[k]) >= 0x80)
          return make_error(Errc::kInvalidArgument, "non-ASCII character in '[…]' set at byte " + std::to_string(k));
      i = end - 1;
    }
  }
  return {};
}

namespace {

// glob_match for a pattern that passed validate_glob.
bool match_validated(std::string_view pattern, std::string_view name) {
  std::size_t p = 0;
  std::size_t n = 0;
  // Single backtrack point: the last '*' seen and the name position it currently absorbs up to.
  // Because '*' matches anything, retrying only the most recent star is complete.
  std::size_t star_p = std::string_view::npos;
  std::size_t star_n = 0;
  while (n < name.size()) {
    if (p < pattern.size() && pattern[p] == '*') {
      star_p = p++;
      star_n = n;
      continue;
    }
    std::size_t p_next = 0;
    std::size_t n_next = 0;
    if (p < pattern.size() && match_one(pattern, p, name, n, p_next, n_next)) {
      p = p_next;
      n = n_next;
      continue;
    }
    if (star_p == std::string_view::npos) return false;
    p = star_p + 1;
    star_n = next_char(name, star_n);
    n = star_n;
  }
  while (p < pattern.size() && pattern[p] == '*') ++p;
  return p == pattern.size();
}

}  // namespace

bool glob_match(std::string_view pattern, std::string_view name) {
  return validate_glob(pattern) && match_validated(pattern, name);
}

StreamSelection StreamSelection::all() {
  return StreamSelection({"*"});
}

Expected<StreamSelection> StreamSelection::from_globs(std::vector<std::string> globs) {
  if (globs.empty()) return make_error(Errc::kInvalidArgument, "no pattern given");
  if (globs.size() > kMaxGlobsPerSelection)
    return make_error(Errc::kInvalidArgument, "more than " + std::to_string(kMaxGlobsPerSelection) + " patterns");
  for (const std::string& g : globs) {
    if (auto ok = validate_glob(g); !ok) return ok.error();
  }
  return StreamSelection(std::move(globs));
}

bool StreamSelection::matches(std::string_view stream) const {
  for (const std::string& g : globs_)
    if (match_validated(g, stream)) return true;
  return false;
}

}  // namespace gaitd::proto
