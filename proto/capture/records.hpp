#pragma once
// Typed payloads of the JSON capture records (CAPTURE.md "Record types").
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "core/expected.hpp"

namespace gaitd::proto::capture {

struct DeviceRecord {       // kDeviceAdded
  std::uint16_t index = 0;  // the device index used by this device's other records
  std::string driver;       // "xsens-mti", "shimmer3"
  std::string port;         // as configured
  std::string name;         // device id or configured name
  std::string config_json;  // optional: the [[device]] table as a JSON object ("" = none)
};

struct DeviceRemovedRecord {  // kDeviceRemoved
  std::uint16_t index = 0;
  std::string reason;
};

struct MarkRecord {  // kMark
  std::string label;
  std::vector<std::string> streams;
};

struct CalibrationRecord {  // kCalibration: a calibration request, replayed at the same point
  bool ofi = false;
  std::vector<std::string> streams;
};

struct EndRecord {     // kEnd
  std::string reason;  // "stop", "rotate", "error"
  std::string next;    // continuation file name (same directory), "rotate" only
};

std::string encode_payload(const DeviceRecord& r);
std::string encode_payload(const DeviceRemovedRecord& r);
std::string encode_payload(const MarkRecord& r);
std::string encode_payload(const CalibrationRecord& r);
std::string encode_payload(const EndRecord& r);

// Decoders validate types and bounds; errors are Errc::kCorrupt with the offending field.
Expected<DeviceRecord> decode_device_added(std::span<const std::uint8_t> payload);
Expected<DeviceRemovedRecord> decode_device_removed(std::span<const std::uint8_t> payload);
Expected<MarkRecord> decode_mark(std::span<const std::uint8_t> payload);
Expected<CalibrationRecord> decode_calibration(std::span<const std::uint8_t> payload);
Expected<EndRecord> decode_end(std::span<const std::uint8_t> payload);

}  // namespace gaitd::proto::capture
