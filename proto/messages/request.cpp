#include "proto/messages/request.hpp"

#include <algorithm>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <vector>

#include "proto/messages/encode.hpp"
#include "proto/messages/json_reader.hpp"
#include "proto/messages/json_writer.hpp"
#include "proto/protocol_version.hpp"

namespace gaitd::proto {
namespace {

using Json = nlohmann::json;

Error bad_json(std::string message) {
  return make_error(Errc::kProtocol, std::move(message));
}
Error bad_arg(std::string message) {
  return make_error(Errc::kInvalidArgument, std::move(message));
}

// Field access with the error messages PROTOCOL.md promises ("bad_arg naming the field").
class Fields {
 public:
  Fields(const Json& object, std::string_view cmd) : object_(object), cmd_(cmd) {}

  Expected<void> only(std::initializer_list<std::string_view> allowed) const {
    for (const auto& item : object_.items()) {
      const std::string& k = item.key();
      if (k == "cmd" || k == "id") continue;
      if (std::find(allowed.begin(), allowed.end(), k) == allowed.end())
        return bad_arg("unknown field " + quote_text(k) + " for cmd \"" + std::string(cmd_) + "\"");
    }
    return {};
  }

  const Json* find(std::string_view name) const {
    const auto it = object_.find(name);
    return it == object_.end() ? nullptr : &*it;
  }

  Expected<bool> boolean(std::string_view name, bool fallback) const {
    const Json* v = find(name);
    if (!v) return fallback;
    if (!v->is_boolean()) return bad_arg(field(name) + " must be true or false");
    return v->get<bool>();
  }

  Expected<std::uint32_t> integer(std::string_view name, std::uint32_t lo, std::uint32_t hi,
                                  std::uint32_t fallback) const {
    const Json* v = find(name);
    if (!v) return fallback;
    return integer_value(*v, name, lo, hi);
  }

  Expected<std::uint32_t> integer_value(const Json& v, std::string_view name, std::uint32_t lo,
                                        std::uint32_t hi) const {
    const std::string range = " (" + std::to_string(lo) + ".." + std::to_string(hi) + ")";
    if (!v.is_number_integer()) return bad_arg(field(name) + " must be an integer" + range);
    if (v.is_number_unsigned()) {
      const auto u = v.get<std::uint64_t>();
      if (u >= lo && u <= hi) return static_cast<std::uint32_t>(u);
    } else {
      const auto s = v.get<std::int64_t>();
      if (s >= static_cast<std::int64_t>(lo) && s <= static_cast<std::int64_t>(hi))
        return static_cast<std::uint32_t>(s);
    }
    return bad_arg(field(name) + " out of range" + range);
  }

  // A string of at most max_bytes, without control characters. `required` or `fallback`.
  Expected<std::string> text(std::string_view name, std::size_t max_bytes, bool required,
                             std::string fallback = {}) const {
    const Json* v = find(name);
    if (!v) {
      if (required) return bad_arg(field(name) + " is required");
      return fallback;
    }
    if (!v->is_string()) return bad_arg(field(name) + " must be a string");
    const auto& s = v->get_ref<const std::string&>();
    if (s.size() > max_bytes) return bad_arg(field(name) + " longer than " + std::to_string(max_bytes) + " bytes");
    for (unsigned char c : s)
      if (c < 0x20 || c == 0x7F) return bad_arg(field(name) + " contains a control character");
    return s;
  }

  // "streams": a glob or an array of globs; "*" when absent.
  Expected<StreamSelection> streams() const {
    const Json* v = find("streams");
    if (!v) return StreamSelection::all();
    std::vector<std::string> globs;
    if (v->is_string()) {
      globs.push_back(v->get<std::string>());
    } else if (v->is_array()) {
      if (v->size() > kMaxGlobsPerSelection)
        return bad_arg("field \"streams\" has more than " + std::to_string(kMaxGlobsPerSelection) + " patterns");
      for (const Json& g : *v) {
        if (!g.is_string()) return bad_arg("field \"streams\" must hold strings");
        globs.push_back(g.get<std::string>());
      }
    } else {
      return bad_arg("field \"streams\" must be a glob string or an array of them");
    }
    auto selection = StreamSelection::from_globs(std::move(globs));
    if (!selection) return bad_arg("field \"streams\": " + selection.error().message);
    return selection;
  }

  static std::string field(std::string_view name) { return "field \"" + std::string(name) + "\""; }

 private:
  const Json& object_;
  std::string_view cmd_;
};

Expected<RequestBody> parse_watch(const Fields& f) {
  if (auto ok = f.only({"enable", "classes", "streams", "profile", "sample_decimation"}); !ok) return ok.error();
  WatchRequest w;
  auto enable = f.boolean("enable", true);
  if (!enable) return enable.error();
  w.enable = *enable;
  if (const Json* classes = f.find("classes")) {
    if (!classes->is_array()) return bad_arg("field \"classes\" must be an array of class names");
    if (classes->empty()) return bad_arg("field \"classes\" is empty (send enable:false to stop watching)");
    if (classes->size() > kServerClassCount) return bad_arg("field \"classes\" has too many entries");
    w.classes = ClassSet{};
    for (const Json& c : *classes) {
      if (!c.is_string()) return bad_arg("field \"classes\" must hold strings");
      const auto& name = c.get_ref<const std::string&>();
      const auto cls = parse_class(name);
      if (!cls) return bad_arg("field \"classes\": unknown class " + quote_text(name));
      if (!kWatchableClasses.contains(*cls))
        return bad_arg("field \"classes\": " + quote_text(name) + " cannot be watched");
      w.classes.insert(*cls);
    }
  }
  auto streams = f.streams();
  if (!streams) return streams.error();
  w.streams = std::move(*streams);
  if (const Json* profile = f.find("profile")) {
    if (profile->is_boolean()) {
      w.profile_points = profile->get<bool>() ? kDefaultProfilePoints : 0;
    } else {
      auto points = f.integer_value(*profile, "profile", 0, kMaxProfilePoints);
      if (!points)
        return bad_arg("field \"profile\" must be true, false or a point count 0 or 2.." +
                       std::to_string(kMaxProfilePoints));
      if (*points == 1) return bad_arg("field \"profile\": a profile needs at least 2 points");
      w.profile_points = *points;
    }
  }
  auto decimation = f.integer("sample_decimation", 1, kMaxSampleDecimation, 1);
  if (!decimation) return decimation.error();
  w.sample_decimation = *decimation;
  return RequestBody(std::move(w));
}

Expected<RequestBody> parse_mark(const Fields& f) {
  if (auto ok = f.only({"streams", "label"}); !ok) return ok.error();
  MarkRequest m;
  auto streams = f.streams();
  if (!streams) return streams.error();
  m.streams = std::move(*streams);
  auto label = f.text("label", kMaxLabelBytes, false);
  if (!label) return label.error();
  m.label = std::move(*label);
  return RequestBody(std::move(m));
}

Expected<RequestBody> parse_calibrate(const Fields& f) {
  if (auto ok = f.only({"streams", "ofi"}); !ok) return ok.error();
  CalibrateRequest c;
  auto streams = f.streams();
  if (!streams) return streams.error();
  c.streams = std::move(*streams);
  auto ofi = f.boolean("ofi", false);
  if (!ofi) return ofi.error();
  c.ofi = *ofi;
  return RequestBody(std::move(c));
}

Expected<RequestBody> parse_record(const Fields& f) {
  if (auto ok = f.only({"action", "name"}); !ok) return ok.error();
  RecordRequest r;
  auto action = f.text("action", 16, true);
  if (!action) return action.error();
  if (*action == "start") {
    r.action = RecordAction::kStart;
  } else if (*action == "stop") {
    r.action = RecordAction::kStop;
  } else if (*action == "status") {
    r.action = RecordAction::kStatus;
  } else {
    return bad_arg("field \"action\" must be \"start\", \"stop\" or \"status\"");
  }
  if (f.find("name") && r.action != RecordAction::kStart)
    return bad_arg("field \"name\" is only allowed with action \"start\"");
  auto name = f.text("name", kMaxRecordNameBytes, false);
  if (!name) return name.error();
  r.name = std::move(*name);
  return RequestBody(std::move(r));
}

template <class Body>
Expected<RequestBody> parse_bare(const Fields& f) {
  if (auto ok = f.only({}); !ok) return ok.error();
  return RequestBody(Body{});
}

struct CommandEntry {
  std::string_view name;
  Expected<RequestBody> (*parse)(const Fields&);
};
constexpr CommandEntry kCommands[] = {
    {"watch", parse_watch},
    {"devices", parse_bare<DevicesRequest>},
    {"mark", parse_mark},
    {"calibrate", parse_calibrate},
    {"record", parse_record},
    {"stats", parse_bare<StatsRequest>},
    {"ping", parse_bare<PingRequest>},
};
// command_name indexes kCommands by the variant index: keep both in the same order.
static_assert(std::size(kCommands) == std::variant_size_v<RequestBody>);

}  // namespace

std::string_view error_code_name(ErrorCode code) {
  switch (code) {
    case ErrorCode::kBadJson:
      return "bad_json";
    case ErrorCode::kUnknownCmd:
      return "unknown_cmd";
    case ErrorCode::kBadArg:
      return "bad_arg";
    case ErrorCode::kTooLong:
      return "too_long";
    case ErrorCode::kNoStream:
      return "no_stream";
    case ErrorCode::kBusy:
      return "busy";
    case ErrorCode::kFailed:
      return "failed";
  }
  return "failed";
}

ErrorCode error_code_for(const Error& error) {
  switch (error.code) {
    case Errc::kProtocol:
      return ErrorCode::kBadJson;
    case Errc::kNotFound:
      return ErrorCode::kUnknownCmd;
    case Errc::kInvalidArgument:
      return ErrorCode::kBadArg;
    case Errc::kOutOfRange:
      return ErrorCode::kTooLong;
    case Errc::kBusy:
      return ErrorCode::kBusy;
    default:
      return ErrorCode::kFailed;
  }
}

std::string_view command_name(const RequestBody& body) {
  return kCommands[body.index()].name;
}

bool is_blank_line(std::string_view line) {
  return line.find_first_not_of(" \t\r\n") == std::string_view::npos;
}

Expected<Request> parse_request(std::string_view line) {
  // The line without its '\n' may hold kMaxLineBytes − 1 bytes (PROTOCOL.md "Framing").
  if (line.size() >= kMaxLineBytes)
    return make_error(Errc::kOutOfRange,
                      "request longer than " + std::to_string(kMaxLineBytes) + " bytes including the newline");
  auto parsed = parse_json_bounded(line, kMaxRequestDepth);
  if (!parsed) return bad_json(parsed.error().message);
  const Json& root = *parsed;
  if (!root.is_object()) return bad_json("a request must be a JSON object");

  Request request;
  if (const auto id = root.find("id"); id != root.end()) {
    if (id->is_string()) {
      const auto& s = id->get_ref<const std::string&>();
      if (s.size() > kMaxIdBytes) return bad_arg("field \"id\" longer than " + std::to_string(kMaxIdBytes) + " bytes");
      append_json_string(request.id, s);
    } else if (id->is_number_integer()) {
      request.id = id->dump();
    } else {
      return bad_arg("field \"id\" must be a string or an integer");
    }
  }
  const auto cmd = root.find("cmd");
  if (cmd == root.end()) return bad_arg("field \"cmd\" is required");
  if (!cmd->is_string()) return bad_arg("field \"cmd\" must be a string");
  const auto& name = cmd->get_ref<const std::string&>();
  for (const CommandEntry& entry : kCommands) {
    if (entry.name != name) continue;
    auto body = entry.parse(Fields(root, entry.name));
    if (!body) return body.error();
    request.body = std::move(*body);
    return request;
  }
  return make_error(Errc::kNotFound, "unknown cmd " + quote_text(name));
}

}  // namespace gaitd::proto

namespace gaitd::proto {

RequestEcho peek_request_echo(std::string_view line) {
  RequestEcho echo;
  if (line.size() >= kMaxLineBytes) return echo;
  auto parsed = parse_json_bounded(line, kMaxRequestDepth);
  if (!parsed) return echo;
  const Json& root = *parsed;
  if (!root.is_object()) return echo;
  if (const auto id = root.find("id"); id != root.end()) {
    if (id->is_string() && id->get_ref<const std::string&>().size() <= kMaxIdBytes) {
      append_json_string(echo.id, id->get_ref<const std::string&>());
    } else if (id->is_number_integer()) {
      echo.id = id->dump();
    }
  }
  if (const auto cmd = root.find("cmd"); cmd != root.end() && cmd->is_string()) {
    for (const CommandEntry& entry : kCommands)
      if (entry.name == cmd->get_ref<const std::string&>()) echo.cmd = std::string(entry.name);
  }
  return echo;
}

}  // namespace gaitd::proto
