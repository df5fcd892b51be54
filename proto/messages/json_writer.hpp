#pragma once
// A small append-only JSON writer for server objects (PROTOCOL.md "Framing").
//
// Why not nlohmann::json for output: server objects must keep "class" first and a fixed key order,
// doubles must be printed in the shortest form that round-trips (std::to_chars, so a replay is
// byte-identical), and SAMPLE objects are written thousands of times a second per client, where
// building a DOM per object would allocate per field. Parsing (requests) does use nlohmann.
#include <cstdint>
#include <string>
#include <string_view>

namespace gaitd::proto {

// True if `text` is well-formed UTF-8 (no overlong forms, no surrogates, nothing above U+10FFFF).
bool is_valid_utf8(std::string_view text);

// The longest prefix of `text` of at most `max_bytes` bytes that does not split a UTF-8 sequence.
std::string_view utf8_prefix(std::string_view text, std::size_t max_bytes);

// Appends the shortest decimal form of a finite `value` that parses back to the same double
// (negative zero is written as 0).
void append_double(std::string& out, double value);

// Appends `text` as a JSON string literal. Control characters are escaped; bytes that are not
// well-formed UTF-8 are replaced by U+FFFD so that every line the server writes is valid UTF-8.
void append_json_string(std::string& out, std::string_view text);

class JsonWriter {
 public:
  // `out` is kept and appended to; it must outlive the writer.
  explicit JsonWriter(std::string& out) : out_(out) {}

  JsonWriter& begin_object();
  JsonWriter& end_object();
  JsonWriter& begin_array();
  JsonWriter& end_array();
  // `name` is one of our own ASCII key literals; it is written without escaping.
  JsonWriter& key(std::string_view name);

  JsonWriter& value(std::string_view text);
  JsonWriter& value(const char* text) { return value(std::string_view(text)); }
  JsonWriter& value(bool flag);
  JsonWriter& value(std::int64_t number);
  JsonWriter& value(std::uint64_t number);
  JsonWriter& value(int number) { return value(static_cast<std::int64_t>(number)); }
  JsonWriter& value(unsigned number) { return value(static_cast<std::uint64_t>(number)); }
  // Precondition: std::isfinite(number). Callers omit non-finite values (PROTOCOL.md: absent
  // values are omitted, never null); a non-finite value here is a bug and writes 0.
  JsonWriter& value(double number);
  // Pre-serialised JSON (an echoed request id), written verbatim.
  JsonWriter& raw(std::string_view json);

  template <class T>
  JsonWriter& field(std::string_view name, const T& v) {
    key(name);
    return value(v);
  }
  // Writes the field only if `number` is finite; returns whether it was written.
  bool finite_field(std::string_view name, double number);

  // Terminates the line (PROTOCOL.md: one object per line).
  void newline() { out_.push_back('\n'); }

 private:
  void separate();

  std::string& out_;
  // Bit d set: the container at depth d already holds an element (the next one needs a comma).
  std::uint64_t has_element_ = 0;
  int depth_ = 0;
  bool after_key_ = false;
};

}  // namespace gaitd::proto
