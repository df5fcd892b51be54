#pragma once
// Helpers shared by the Xsens unit tests: a recording SessionSink and builders for device frames.
#include <cstdint>
#include <string>
#include <vector>

#include "drivers/session.hpp"
#include "drivers/xsens_mti/messages.hpp"
#include "drivers/xsens_mti/mtdata.hpp"
#include "drivers/xsens_mti/mtdata2.hpp"
#include "drivers/xsens_mti/xbus.hpp"

namespace gaitd::drivers::xsens::test {

using Bytes = std::vector<std::uint8_t>;

class RecordingSink : public SessionSink {
 public:
  void on_stream(std::size_t index, const core::StreamInfo& info) override {
    stream_indices.push_back(index);
    streams.push_back(info);
  }
  void on_sample(const core::RawSample& sample) override { samples.push_back(sample); }
  void on_device_info(const DeviceInfo& info) override { infos.push_back(info); }
  void on_device_message(std::string_view text) override { messages.emplace_back(text); }

  std::vector<std::size_t> stream_indices;
  std::vector<core::StreamInfo> streams;
  std::vector<core::RawSample> samples;
  std::vector<DeviceInfo> infos;
  std::vector<std::string> messages;
};

struct Mtdata2Sample {
  std::uint16_t counter = 0;
  std::uint32_t fine = 0;
  core::Vec3 acc{0.0, 0.0, 9.81};
  core::Vec3 gyro{0.01, -0.02, 0.03};
  core::Vec3 mag{0.5, 0.1, -0.8};
  std::uint32_t status = 0;
  bool with_counter = true;
  bool with_time = true;
  bool with_gyro = true;
  bool with_mag = true;
};

inline Bytes mtdata2_frame(const Mtdata2Sample& s) {
  Bytes p;
  if (s.with_counter) {
    Bytes c;
    put_u16(c, s.counter);
    put_packet(p, xdi::kPacketCounter, c);
  }
  if (s.with_time) {
    Bytes t;
    put_u32(t, s.fine);
    put_packet(p, xdi::kSampleTimeFine, t);
  }
  put_vec3_packet(p, xdi::kAcceleration, s.acc);
  if (s.with_gyro) put_vec3_packet(p, xdi::kRateOfTurn, s.gyro);
  if (s.with_mag) put_vec3_packet(p, xdi::kMagneticField, s.mag);
  Bytes w;
  put_u32(w, s.status);
  put_packet(p, xdi::kStatusWord, w);
  return make_frame(mid::kMtData2, p);
}

inline Bytes output_configuration_ack(std::uint16_t rate) {
  const std::vector<OutputEntry> entries = {{xdi::kPacketCounter, 0xFFFF}, {xdi::kSampleTimeFine, 0xFFFF},
                                            {xdi::kAcceleration, rate},    {xdi::kRateOfTurn, rate},
                                            {xdi::kMagneticField, 100},    {xdi::kStatusWord, 0xFFFF}};
  return make_frame(mid::kOutputConfigurationAck, serialize_output_configuration(entries));
}

// Legacy MTData in the driver's layout: calibrated acc, gyr, mag as float32, then the sample counter.
inline Bytes legacy_frame(std::uint16_t counter, const core::Vec3& acc, const core::Vec3& gyr, const core::Vec3& mag) {
  Bytes p;
  for (const core::Vec3* v : {&acc, &gyr, &mag})
    for (int i = 0; i < 3; ++i) write_real(p, (*v)[i], Precision::kFloat32);
  put_u16(p, counter);
  return make_frame(mid::kMtData, p);
}

inline Bytes configuration_frame(std::uint32_t device_id, std::uint16_t period, std::uint16_t mode,
                                 std::uint32_t settings, std::uint16_t data_length) {
  Configuration c;
  c.master_id = device_id;
  c.device_id = device_id;
  c.period = period;
  c.output_mode = mode;
  c.output_settings = settings;
  c.data_length = data_length;
  return make_frame(mid::kConfiguration, c.serialize());
}

inline void append(Bytes& to, const Bytes& from) {
  to.insert(to.end(), from.begin(), from.end());
}

}  // namespace gaitd::drivers::xsens::test
