#pragma once
// Bounded JSON parsing for untrusted text (client requests, capture metadata and record payloads).
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "core/expected.hpp"

namespace gaitd::proto {

// Parses `text` as exactly one JSON value. Never throws. Refuses (Errc::kProtocol, with a message)
// malformed JSON and invalid UTF-8, numbers that overflow a double, nesting deeper than `max_depth`
// (refused before it is allocated) and duplicate object keys (nlohmann would silently keep the last).
Expected<nlohmann::json> parse_json_bounded(std::string_view text, int max_depth);

// `text` as a JSON string literal, cut to 64 bytes with "…": for quoting client input in messages.
std::string quote_text(std::string_view text);

}  // namespace gaitd::proto
