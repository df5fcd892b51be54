#pragma once
// Helpers shared by the Shimmer3 unit tests: a recording sink, hex parsing and a data-packet writer
// that lays out channels exactly as docs/reference/shimmer3.md §4 says (independently of the codec).
#include <atomic>
#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "drivers/session.hpp"
#include "drivers/shimmer3/crc.hpp"

namespace gaitd::drivers::shimmer3::testing {

inline std::vector<std::uint8_t> hex(std::string_view text) {
  std::vector<std::uint8_t> out;
  int nibble = -1;
  for (char c : text) {
    int v = -1;
    if (c >= '0' && c <= '9')
      v = c - '0';
    else if (c >= 'a' && c <= 'f')
      v = c - 'a' + 10;
    else if (c >= 'A' && c <= 'F')
      v = c - 'A' + 10;
    else
      continue;
    if (nibble < 0) {
      nibble = v;
    } else {
      out.push_back(static_cast<std::uint8_t>(nibble * 16 + v));
      nibble = -1;
    }
  }
  return out;
}

inline std::vector<std::uint8_t> concat(std::initializer_list<std::vector<std::uint8_t>> parts) {
  std::vector<std::uint8_t> out;
  for (const auto& p : parts) out.insert(out.end(), p.begin(), p.end());
  return out;
}

struct RecordingSink final : SessionSink {
  std::map<std::size_t, core::StreamInfo> streams;
  // Optional: set *stop once this many samples arrived (ends Driver::stream in tests).
  std::atomic<bool>* stop = nullptr;
  std::size_t stop_after = 0;
  std::size_t stream_events = 0;
  std::vector<core::RawSample> samples;
  std::vector<std::string> messages;
  DeviceInfo info;
  void on_stream(std::size_t index, const core::StreamInfo& s) override {
    streams[index] = s;
    ++stream_events;
  }
  void on_sample(const core::RawSample& sample) override {
    samples.push_back(sample);
    if (stop != nullptr && samples.size() >= stop_after) stop->store(true);
  }
  void on_device_info(const DeviceInfo& i) override { info = i; }
  void on_device_message(std::string_view text) override { messages.emplace_back(text); }
  std::vector<core::RawSample> of(std::size_t stream) const {
    std::vector<core::RawSample> out;
    for (const auto& s : samples)
      if (s.stream == stream) out.push_back(s);
    return out;
  }
  int index_of(const std::string& suffix) const {
    for (const auto& [i, s] : streams)
      if (s.name.size() >= suffix.size() && s.name.compare(s.name.size() - suffix.size(), suffix.size(), suffix) == 0)
        return static_cast<int>(i);
    return -1;
  }
};

inline void put_le16(std::vector<std::uint8_t>& out, int v) {
  out.push_back(static_cast<std::uint8_t>(v & 0xFF));
  out.push_back(static_cast<std::uint8_t>((v >> 8) & 0xFF));
}
inline void put_be16(std::vector<std::uint8_t>& out, int v) {
  out.push_back(static_cast<std::uint8_t>((v >> 8) & 0xFF));
  out.push_back(static_cast<std::uint8_t>(v & 0xFF));
}

// One LN + WR + mag (+ gyro) packet in the firmware's channel order (§3.2): LN X,Y,Z; gyro X,Y,Z
// (BE); WR X,Y,Z (LE); mag X,Z,Y BE for LSM303DLHC, X,Y,Z LE for LSM303AHTR.
struct PacketValues {
  std::uint32_t ts = 0;
  int ln[3] = {2047, 2047, 2047};
  int gyro[3] = {0, 0, 0};
  int wr[3] = {0, 0, 0};
  int mag[3] = {0, 0, 0};
};
inline std::vector<std::uint8_t> make_packet(const PacketValues& v, int ts_bytes, bool ahtr, bool gyro, int crc = 0) {
  std::vector<std::uint8_t> out = {0x00};
  out.push_back(static_cast<std::uint8_t>(v.ts & 0xFF));
  out.push_back(static_cast<std::uint8_t>((v.ts >> 8) & 0xFF));
  if (ts_bytes == 3) out.push_back(static_cast<std::uint8_t>((v.ts >> 16) & 0xFF));
  for (int a = 0; a < 3; ++a) put_le16(out, v.ln[a]);
  if (gyro)
    for (int a = 0; a < 3; ++a) put_be16(out, v.gyro[a]);
  for (int a = 0; a < 3; ++a) put_le16(out, v.wr[a]);
  if (ahtr) {
    for (int a = 0; a < 3; ++a) put_le16(out, v.mag[a]);
  } else {
    put_be16(out, v.mag[0]);
    put_be16(out, v.mag[2]);
    put_be16(out, v.mag[1]);
  }
  if (crc > 0) {
    std::uint8_t c[2];
    write_crc(out, crc, c);
    out.insert(out.end(), c, c + crc);
  }
  return out;
}

// The inquiry a device sends for LN + [gyro] + WR + mag at `ticks`, with WR range code in config byte0.
inline std::vector<std::uint8_t> make_inquiry(std::uint16_t ticks, bool ahtr, bool gyro, std::uint8_t range_code = 0,
                                              int crc = 0) {
  std::vector<std::uint8_t> out = {0xFF, 0x02};
  put_le16(out, ticks);
  out.push_back(static_cast<std::uint8_t>(0x90 | (range_code << 2)));  // ODR code 9, range
  out.push_back(0x9B);
  out.push_back(0x39);  // mag gain 1, mag ODR 6, gyro range 1
  out.push_back(0x08);
  std::vector<std::uint8_t> ids = {0x00, 0x01, 0x02};
  if (gyro) ids.insert(ids.end(), {0x0A, 0x0B, 0x0C});
  ids.insert(ids.end(), {0x04, 0x05, 0x06});
  if (ahtr)
    ids.insert(ids.end(), {0x07, 0x08, 0x09});
  else
    ids.insert(ids.end(), {0x07, 0x09, 0x08});
  out.push_back(static_cast<std::uint8_t>(ids.size()));
  out.push_back(0x01);
  out.insert(out.end(), ids.begin(), ids.end());
  if (crc > 0) {
    std::uint8_t c[2];
    write_crc(out, crc, c);
    out.insert(out.end(), c, c + crc);
  }
  return out;
}

}  // namespace gaitd::drivers::shimmer3::testing
