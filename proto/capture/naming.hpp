#pragma once
// Capture file names (CAPTURE.md "File names"): the configured template, the sanitising of a
// client-given recording name, and continuation-file names. A name produced here is always a plain
// file name — never empty, never "." or "..", no path separator — so it cannot leave the capture
// directory whatever the client sent.
#include <cstdint>
#include <string>
#include <string_view>

#include "core/expected.hpp"
#include "proto/messages/state.hpp"

namespace gaitd::proto::capture {

inline constexpr std::size_t kMaxNameBytes = 64;       // a sanitised recording name
inline constexpr std::size_t kMaxBaseNameBytes = 200;  // an expanded template (file names ≤ 255 bytes)
inline constexpr std::string_view kDefaultName = "capture";
inline constexpr std::string_view kDefaultTemplate = "{name}-{start}";

// Keeps ASCII letters, digits, '-', '_' and single '.'; every other byte (path separators, spaces,
// control characters, non-ASCII) becomes '_'; runs of '_' and of '.' collapse; leading and trailing
// '.', '_', '-' are dropped (no hidden files, nothing that looks like an option); the result is cut
// to `max_bytes`. An empty result becomes kDefaultName.
std::string sanitize_name(std::string_view name, std::size_t max_bytes = kMaxNameBytes);

struct NameFields {
  std::string name;  // the recording name (sanitised by expand_template)
  WallTime start;    // recording start
  std::string host;  // host name
};

// Checks that a template only uses the known placeholders: {name}, {start} (20240501T123456Z),
// {date} (20240501), {time} (123456), {host}. The message names the unknown one.
Expected<void> validate_template(std::string_view file_template);

// The base name for a recording: the template expanded, then sanitised (≤ kMaxBaseNameBytes).
Expected<std::string> expand_template(std::string_view file_template, const NameFields& fields);

// "<base>.gaitcap" for index 0, "<base>.001.gaitcap" for the first continuation, and so on.
std::string capture_file_name(std::string_view base, std::uint32_t index);

// True if `name` is a plain file name sanitize_name could have produced plus an extension: the
// reader uses this before following a capture's "next" reference to a continuation file.
bool is_safe_file_name(std::string_view name);

}  // namespace gaitd::proto::capture
