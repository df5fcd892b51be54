#include "drivers/xsens_mti/xbus.hpp"

#include <cstdio>

namespace gaitd::drivers::xsens {

const char* message_name(std::uint8_t message_id) {
  switch (message_id) {
    case mid::kReqDid:
      return "ReqDID";
    case mid::kDeviceId:
      return "DeviceID";
    case mid::kInitMt:
      return "InitMT";
    case mid::kInitMtResults:
      return "InitMTResults";
    case mid::kPeriod:
      return "Req/SetPeriod";
    case mid::kPeriodAck:
      return "PeriodAck";
    case mid::kReqDataLength:
      return "ReqDataLength";
    case mid::kDataLength:
      return "DataLength";
    case mid::kReqConfiguration:
      return "ReqConfiguration";
    case mid::kConfiguration:
      return "Configuration";
    case mid::kRestoreFactoryDef:
      return "RestoreFactoryDef";
    case mid::kRestoreFactoryDefAck:
      return "RestoreFactoryDefAck";
    case mid::kGoToMeasurement:
      return "GoToMeasurement";
    case mid::kGoToMeasurementAck:
      return "GoToMeasurementAck";
    case mid::kReqFwRev:
      return "ReqFWRev";
    case mid::kFirmwareRev:
      return "FirmwareRev";
    case mid::kBaudrate:
      return "Req/SetBaudrate";
    case mid::kBaudrateAck:
      return "BaudrateAck";
    case mid::kReqProductCode:
      return "ReqProductCode";
    case mid::kProductCode:
      return "ProductCode";
    case mid::kReqHardwareVersion:
      return "ReqHardwareVersion";
    case mid::kHardwareVersion:
      return "HardwareVersion";
    case mid::kRunSelftest:
      return "RunSelftest";
    case mid::kSelftestResults:
      return "SelftestResults";
    case mid::kSyncSettings:
      return "Req/SetSyncSettings";
    case mid::kSyncSettingsAck:
      return "SyncSettingsAck";
    case mid::kGoToConfig:
      return "GoToConfig";
    case mid::kGoToConfigAck:
      return "GoToConfigAck";
    case mid::kMtData:
      return "MTData";
    case mid::kReqData:
      return "ReqData";
    case mid::kReqDataAck:
      return "ReqDataAck";
    case mid::kMtData2:
      return "MTData2";
    case mid::kWakeUp:
      return "WakeUp";
    case mid::kWakeUpAck:
      return "WakeUpAck";
    case mid::kReset:
      return "Reset";
    case mid::kResetAck:
      return "ResetAck";
    case mid::kError:
      return "Error";
    case mid::kWarning:
      return "Warning";
    case mid::kOptionFlags:
      return "Req/SetOptionFlags";
    case mid::kOptionFlagsAck:
      return "OptionFlagsAck";
    case mid::kUtcTime:
      return "Req/SetUTCTime";
    case mid::kUtcTimeAck:
      return "UTCTime";
    case mid::kReqAvailableFilterProfiles:
      return "ReqAvailableFilterProfiles";
    case mid::kAvailableFilterProfiles:
      return "AvailableFilterProfiles";
    case mid::kFilterProfile:
      return "Req/SetFilterProfile";
    case mid::kFilterProfileAck:
      return "FilterProfileAck";
    case mid::kLatLonAlt:
      return "Req/SetLatLonAlt";
    case mid::kLatLonAltAck:
      return "LatLonAltAck";
    case mid::kLocationId:
      return "Req/SetLocationID";
    case mid::kLocationIdAck:
      return "LocationIDAck";
    case mid::kExtOutputMode:
      return "Req/SetExtOutputMode";
    case mid::kExtOutputModeAck:
      return "ExtOutputModeAck";
    case mid::kPortConfig:
      return "Req/SetPortConfig";
    case mid::kPortConfigAck:
      return "PortConfigAck";
    case mid::kStringOutputType:
      return "Req/SetStringOutputType";
    case mid::kStringOutputTypeAck:
      return "StringOutputTypeAck";
    case mid::kReqEmts:
      return "ReqEMTS";
    case mid::kEmtsData:
      return "EMTSData";
    case mid::kResetOrientation:
      return "ResetOrientation";
    case mid::kResetOrientationAck:
      return "ResetOrientationAck";
    case mid::kOutputConfiguration:
      return "Req/SetOutputConfiguration";
    case mid::kOutputConfigurationAck:
      return "OutputConfigurationAck";
    case mid::kOutputMode:
      return "Req/SetOutputMode";
    case mid::kOutputModeAck:
      return "OutputModeAck";
    case mid::kOutputSettings:
      return "Req/SetOutputSettings";
    case mid::kOutputSettingsAck:
      return "OutputSettingsAck";
    case mid::kOutputSkipFactor:
      return "Req/SetOutputSkipFactor";
    case mid::kOutputSkipFactorAck:
      return "OutputSkipFactorAck";
    case mid::kErrorMode:
      return "Req/SetErrorMode";
    case mid::kErrorModeAck:
      return "ErrorModeAck";
    case mid::kTransmitDelay:
      return "Req/SetTransmitDelay";
    case mid::kTransmitDelayAck:
      return "TransmitDelayAck";
    case mid::kCanConfig:
      return "CanConfig";
    case mid::kCanOutputConfig:
      return "CanOutputConfig";
    case mid::kAlignmentRotation:
      return "Req/SetAlignmentRotation";
    case mid::kAlignmentRotationAck:
      return "AlignmentRotationAck";
    default:
      return nullptr;
  }
}

const char* error_name(std::uint8_t code) {
  // xbus.md §2 "Error codes sent on the wire" ([LLCP] Table 5, SDK xsresultvalue.h).
  switch (code) {
    case 0x01:
      return "no bus communication";
    case 0x02:
      return "bus not ready";
    case 0x03:
      return "invalid period";
    case 0x04:
      return "invalid / unimplemented message";
    case 0x10:
      return "InitBus failure 1";
    case 0x11:
      return "InitBus failure 2";
    case 0x12:
      return "InitBus failure 3";
    case 0x14:
      return "SetBID failure 1";
    case 0x15:
      return "SetBID failure 2";
    case 0x18:
      return "measurement failure 1";
    case 0x19:
      return "measurement failure 2";
    case 0x1A:
      return "measurement failure 3";
    case 0x1B:
      return "measurement failure 4";
    case 0x1C:
      return "measurement failure 5";
    case 0x1D:
      return "measurement failure 6";
    case 0x1E:
      return "timer overflow (output rate too high, or too much data sent to the MT)";
    case 0x20:
      return "baud rate out of range";
    case 0x21:
      return "invalid parameter";
    case 0x23:
      return "TX PC buffer full";
    case 0x24:
      return "TX PC buffer overflow";
    case 0x25:
      return "wireless failure";
    case 0x28:
      return "device error";
    case 0x29:
      return "data overflow (baud rate too low)";
    case 0x2A:
      return "buffer overflow";
    case 0x2B:
      return "external trigger error";
    case 0x2C:
      return "sample stream error";
    case 0x2D:
      return "power dip";
    case 0x2E:
      return "over-current";
    case 0x2F:
      return "over-temperature";
    case 0x30:
      return "battery low";
    case 0x31:
      return "invalid filter profile";
    case 0x32:
      return "invalid stored settings";
    case 0x33:
      return "access denied";
    case 0x34:
      return "file error";
    case 0x35:
      return "output config error";
    case 0x36:
      return "file system corrupt";
    case 0x37:
      return "battery system error";
    default:
      return nullptr;
  }
}

std::string describe_error(std::span<const std::uint8_t> error_payload) {
  if (error_payload.empty()) return "Error without a code";
  char text[160];
  const char* name = error_name(error_payload[0]);
  std::snprintf(text, sizeof text, "Error 0x%02X (%s)", error_payload[0], name ? name : "unlisted code");
  std::string out = text;
  // Code 0x28 carries five more bytes (xbus.md §2); show any extra bytes rather than hide them.
  if (error_payload.size() > 1) {
    out += " data";
    for (std::size_t i = 1; i < error_payload.size() && i < 33; ++i) {
      std::snprintf(text, sizeof text, " %02X", error_payload[i]);
      out += text;
    }
    if (error_payload.size() > 33) out += " …";
  }
  return out;
}

std::uint32_t baud_from_code(std::uint8_t code) {
  switch (code) {  // xbus.md §2 baud codes ([LLCP] Table 7; SDK xsbaudcode.h)
    case 0x00:
      return 460800;
    case 0x01:
      return 230400;
    case 0x02:
      return 115200;
    case 0x03:
      return 76800;
    case 0x04:
      return 57600;
    case 0x05:
      return 38400;
    case 0x06:
      return 28800;
    case 0x07:
      return 19200;
    case 0x08:
      return 14400;
    case 0x09:
      return 9600;
    case 0x0A:  // MTi/x firmware ≥ 2.4.6
    case 0x80:  // the legacy code
      return 921600;
    case 0x0B:
      return 4800;
    case 0x0C:
      return 2000000;
    case 0x0D:
      return 4000000;
    default:
      return 0;  // 0x0E: the SDK and LLCP disagree (3.5 M vs 3.6864 M); treat as unknown
  }
}

std::uint8_t checksum_for(std::span<const std::uint8_t> bytes) {
  unsigned sum = 0;
  for (std::uint8_t b : bytes) sum += b;
  return static_cast<std::uint8_t>(0x100 - (sum & 0xFF));
}

void append_frame(std::vector<std::uint8_t>& out, std::uint8_t message_id, std::span<const std::uint8_t> payload,
                  std::uint8_t bid) {
  if (payload.size() > kMaxPayload) payload = payload.first(kMaxPayload);
  const std::size_t start = out.size();
  out.push_back(kPreamble);
  out.push_back(bid);
  out.push_back(message_id);
  if (payload.size() < kExtendedLength) {
    out.push_back(static_cast<std::uint8_t>(payload.size()));
  } else {
    out.push_back(kExtendedLength);
    out.push_back(static_cast<std::uint8_t>(payload.size() >> 8));
    out.push_back(static_cast<std::uint8_t>(payload.size()));
  }
  out.insert(out.end(), payload.begin(), payload.end());
  const std::uint8_t cs = checksum_for(std::span<const std::uint8_t>(out).subspan(start + 1));
  out.push_back(cs);
}

std::vector<std::uint8_t> make_frame(std::uint8_t message_id, std::span<const std::uint8_t> payload, std::uint8_t bid) {
  std::vector<std::uint8_t> out;
  out.reserve(payload.size() + kExtendedOverhead);
  append_frame(out, message_id, payload, bid);
  return out;
}

}  // namespace gaitd::drivers::xsens
