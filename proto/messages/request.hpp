#pragma once
// Client requests (PROTOCOL.md "Requests") and the protocol error codes.
//
// parse_request is a pure function: one line in (without its '\n'), a typed Request or an Error
// out. It never throws and bounds everything it accepts (nesting depth, string lengths, counts),
// so any byte sequence is safe to hand it.
#include <cstdint>
#include <string>
#include <string_view>
#include <variant>

#include "core/expected.hpp"
#include "proto/messages/classes.hpp"
#include "proto/messages/glob.hpp"

namespace gaitd::proto {

// The "code" of an ERROR object (PROTOCOL.md "ERROR").
enum class ErrorCode : std::uint8_t {
  kBadJson,     // not a JSON object, or malformed / duplicate keys / too deep
  kUnknownCmd,  // "cmd" names no command
  kBadArg,      // a field is missing, unknown, of the wrong type or out of range (message names it)
  kTooLong,     // the line exceeded kMaxLineBytes; the server closes the connection after this
  kNoStream,    // the streams selection matched no stream
  kBusy,        // the command conflicts with one in progress (a recording, a calibration)
  kFailed,      // the command was valid but could not be carried out (message says why)
};
std::string_view error_code_name(ErrorCode code);

// How parse_request reports each ErrorCode in Error::code (and error_code_for maps back).
//   kBadJson ↔ Errc::kProtocol, kUnknownCmd ↔ Errc::kNotFound, kBadArg ↔ Errc::kInvalidArgument,
//   kTooLong ↔ Errc::kOutOfRange.
ErrorCode error_code_for(const Error& error);

inline constexpr std::size_t kMaxIdBytes = 128;              // a string "id"
inline constexpr std::size_t kMaxLabelBytes = 256;           // mark "label"
inline constexpr std::size_t kMaxRecordNameBytes = 128;      // record "name" (sanitised by capture/naming)
inline constexpr std::uint32_t kMaxProfilePoints = 512;      // keeps a SEGMENT line far below 64 KiB
inline constexpr std::uint32_t kDefaultProfilePoints = 100;  // "profile": true
inline constexpr std::uint32_t kMaxSampleDecimation = 10000;
inline constexpr int kMaxRequestDepth = 8;

struct WatchRequest {
  bool enable = true;
  ClassSet classes = kDefaultWatchClasses;
  StreamSelection streams = StreamSelection::all();
  std::uint32_t profile_points = 0;     // 0 = no profiles in SEGMENT closed objects
  std::uint32_t sample_decimation = 1;  // send every n-th SAMPLE per stream
  bool operator==(const WatchRequest&) const = default;
};

struct DevicesRequest {
  bool operator==(const DevicesRequest&) const = default;
};

struct MarkRequest {
  StreamSelection streams = StreamSelection::all();
  std::string label;
  bool operator==(const MarkRequest&) const = default;
};

struct CalibrateRequest {
  StreamSelection streams = StreamSelection::all();
  bool ofi = false;  // false: orientation (TRIAD rest window now); true: next segment calibrates OFI
  bool operator==(const CalibrateRequest&) const = default;
};

enum class RecordAction : std::uint8_t { kStart, kStop, kStatus };

struct RecordRequest {
  RecordAction action = RecordAction::kStatus;
  std::string name;  // start only; empty = the default name (capture/naming.hpp); not yet sanitised
  bool operator==(const RecordRequest&) const = default;
};

struct StatsRequest {
  bool operator==(const StatsRequest&) const = default;
};

struct PingRequest {
  bool operator==(const PingRequest&) const = default;
};

using RequestBody =
    std::variant<WatchRequest, DevicesRequest, MarkRequest, CalibrateRequest, RecordRequest, StatsRequest, PingRequest>;

struct Request {
  // The client's "id" re-serialised as compact JSON ("42", "\"abc\""), empty if absent. Every
  // encoder that writes a reply takes it and echoes it verbatim.
  std::string id;
  RequestBody body;
  bool operator==(const Request&) const = default;
};

// "watch", "devices", … for the request's body.
std::string_view command_name(const RequestBody& body);

// Parses one request line (the '\n' removed; a trailing '\r' is tolerated as JSON whitespace).
// Errors carry the Errc of error_code_for and a message that names the offending field or byte.
Expected<Request> parse_request(std::string_view line);

// True for a line holding only JSON whitespace; the server ignores such lines without a reply.
bool is_blank_line(std::string_view line);

}  // namespace gaitd::proto
