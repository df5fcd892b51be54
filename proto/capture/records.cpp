#include "proto/capture/records.hpp"

#include <string_view>

#include "proto/messages/json_reader.hpp"

namespace gaitd::proto::capture {
namespace {

using Json = nlohmann::json;
constexpr int kMaxPayloadDepth = 16;
constexpr std::size_t kMaxStreams = 4096;

std::string dump(const Json& j) {
  // error_handler replace: strings we did not validate (a device name) cannot make dump() throw.
  return j.dump(-1, ' ', false, Json::error_handler_t::replace);
}

Json string_array(const std::vector<std::string>& v) {
  Json a = Json::array();
  for (const std::string& s : v) a.push_back(s);
  return a;
}

Error corrupt(std::string_view what, std::string message) {
  return make_error(Errc::kCorrupt, std::string(what) + " record: " + message);
}

Expected<Json> parse_object(std::string_view what, std::span<const std::uint8_t> payload) {
  auto j = parse_json_bounded(std::string_view(reinterpret_cast<const char*>(payload.data()), payload.size()),
                              kMaxPayloadDepth);
  if (!j) return corrupt(what, j.error().message);
  if (!j->is_object()) return corrupt(what, "payload is not a JSON object");
  return j;
}

Expected<std::string> get_string(std::string_view what, const Json& j, const char* key, bool required) {
  const auto it = j.find(key);
  if (it == j.end()) {
    if (required) return corrupt(what, std::string("missing \"") + key + "\"");
    return std::string();
  }
  if (!it->is_string()) return corrupt(what, std::string("\"") + key + "\" is not a string");
  return it->get<std::string>();
}

Expected<std::uint16_t> get_index(std::string_view what, const Json& j) {
  const auto it = j.find("index");
  if (it == j.end() || !it->is_number_unsigned() || it->get<std::uint64_t>() >= 0xFFFF)
    return corrupt(what, "\"index\" must be an integer 0..65534");
  return static_cast<std::uint16_t>(it->get<std::uint64_t>());
}

Expected<std::vector<std::string>> get_streams(std::string_view what, const Json& j) {
  std::vector<std::string> out;
  const auto it = j.find("streams");
  if (it == j.end()) return out;
  if (!it->is_array() || it->size() > kMaxStreams) return corrupt(what, "\"streams\" is not an array of names");
  for (const Json& s : *it) {
    if (!s.is_string()) return corrupt(what, "\"streams\" holds a non-string");
    out.push_back(s.get<std::string>());
  }
  return out;
}

}  // namespace

std::string encode_payload(const DeviceRecord& r) {
  Json j = {{"index", r.index}, {"driver", r.driver}, {"port", r.port}, {"name", r.name}};
  if (!r.config_json.empty()) {
    auto config = parse_json_bounded(r.config_json, kMaxPayloadDepth);
    if (config && config->is_object()) j["config"] = std::move(*config);
  }
  return dump(j);
}

std::string encode_payload(const DeviceRemovedRecord& r) {
  Json j = {{"index", r.index}};
  if (!r.reason.empty()) j["reason"] = r.reason;
  return dump(j);
}

std::string encode_payload(const MarkRecord& r) {
  Json j = {{"label", r.label}, {"streams", string_array(r.streams)}};
  return dump(j);
}

std::string encode_payload(const CalibrationRecord& r) {
  Json j = {{"kind", r.ofi ? "ofi" : "orientation"}, {"streams", string_array(r.streams)}};
  return dump(j);
}

std::string encode_payload(const EndRecord& r) {
  Json j = {{"reason", r.reason}};
  if (!r.next.empty()) j["next"] = r.next;
  return dump(j);
}

Expected<DeviceRecord> decode_device_added(std::span<const std::uint8_t> payload) {
  constexpr std::string_view what = "device_added";
  auto j = parse_object(what, payload);
  if (!j) return j.error();
  DeviceRecord r;
  auto index = get_index(what, *j);
  if (!index) return index.error();
  r.index = *index;
  for (auto [key, field] : {std::pair{"driver", &r.driver}, {"port", &r.port}, {"name", &r.name}}) {
    auto s = get_string(what, *j, key, std::string_view(key) == "driver");
    if (!s) return s.error();
    *field = std::move(*s);
  }
  if (const auto it = j->find("config"); it != j->end()) {
    if (!it->is_object()) return corrupt(what, "\"config\" is not an object");
    r.config_json = dump(*it);
  }
  return r;
}

Expected<DeviceRemovedRecord> decode_device_removed(std::span<const std::uint8_t> payload) {
  constexpr std::string_view what = "device_removed";
  auto j = parse_object(what, payload);
  if (!j) return j.error();
  DeviceRemovedRecord r;
  auto index = get_index(what, *j);
  if (!index) return index.error();
  r.index = *index;
  auto reason = get_string(what, *j, "reason", false);
  if (!reason) return reason.error();
  r.reason = std::move(*reason);
  return r;
}

Expected<MarkRecord> decode_mark(std::span<const std::uint8_t> payload) {
  constexpr std::string_view what = "mark";
  auto j = parse_object(what, payload);
  if (!j) return j.error();
  MarkRecord r;
  auto label = get_string(what, *j, "label", false);
  if (!label) return label.error();
  r.label = std::move(*label);
  auto streams = get_streams(what, *j);
  if (!streams) return streams.error();
  r.streams = std::move(*streams);
  return r;
}

Expected<CalibrationRecord> decode_calibration(std::span<const std::uint8_t> payload) {
  constexpr std::string_view what = "calibration";
  auto j = parse_object(what, payload);
  if (!j) return j.error();
  CalibrationRecord r;
  auto kind = get_string(what, *j, "kind", true);
  if (!kind) return kind.error();
  if (*kind != "orientation" && *kind != "ofi") return corrupt(what, "\"kind\" must be orientation or ofi");
  r.ofi = *kind == "ofi";
  auto streams = get_streams(what, *j);
  if (!streams) return streams.error();
  r.streams = std::move(*streams);
  return r;
}

Expected<EndRecord> decode_end(std::span<const std::uint8_t> payload) {
  constexpr std::string_view what = "end";
  auto j = parse_object(what, payload);
  if (!j) return j.error();
  EndRecord r;
  auto reason = get_string(what, *j, "reason", true);
  if (!reason) return reason.error();
  r.reason = std::move(*reason);
  auto next = get_string(what, *j, "next", false);
  if (!next) return next.error();
  r.next = std::move(*next);
  return r;
}

}  // namespace gaitd::proto::capture
