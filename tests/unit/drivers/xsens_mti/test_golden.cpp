// Golden decodes of the Xsens captures in tests/data/xsens_mti/ (regression snapshots: README.md
// there): each capture is a raw device byte stream (an MT Manager .mtb is one, xbus.md §6) with a
// header file <name>.txt and its decoded output <name>.golden.csv, printed by the drivers' one golden
// harness (tests/unit/drivers/golden_harness.hpp): XsensSession decodes every capture whole and in
// 7-byte reads and must give the golden text exactly.
//
// Regenerate — captures from the emulator, goldens, and the fuzz seed corpus — explicitly with
//   GAITD_REGENERATE_XSENS_GOLDEN=1 build/release/tests/unit/drivers/xsens_mti/test_xsens_golden
// or only the goldens, from the captures as they are, with GAITD_REGENERATE_XSENS_GOLDEN=decodes,
// and say in the commit why the output changed.
#include <gtest/gtest.h>

#include <algorithm>
#include <sstream>

#include "../golden_harness.hpp"
#include "drivers/xsens_mti/emulator.hpp"
#include "drivers/xsens_mti/session.hpp"
#include "xsens_test_util.hpp"

namespace gaitd::drivers::xsens {
namespace {

using namespace test;  // NOLINT(google-build-using-namespace)
namespace fs = std::filesystem;
using golden::read_file;
using golden::write_file;

constexpr std::int64_t kMs = 1'000'000;

fs::path source_dir() {
  const char* dir = std::getenv("GAITD_SOURCE_DIR");
  return dir ? fs::path(dir) : fs::path(".");
}
fs::path data_dir() {
  return golden::data_dir("xsens_mti");
}

struct Capture {
  const char* name;
  const char* setup;           // for the header file
  std::uint16_t mode = 0;      // SessionOptions for raw legacy streams without Configuration
  std::uint32_t settings = 0;  // (mode 0: none)
};

const Capture kCaptures[] = {
    {"mti100_power_up",
     "MTi-100 powered up without a host: WakeUp, Configuration, eMTS (extended length), then "
     "MTData2 with the IMU defaults (DeltaQ, DeltaV, MagneticField at 100 Hz); scenario static"},
    {"mti100_400hz",
     "MTi-100 configured as the driver does (PacketCounter, SampleTimeFine, Acceleration and "
     "RateOfTurn at 400 Hz, MagneticField at 100 Hz, StatusWord), acks, Configuration, then 2 s of "
     "MTData2; scenario paper:exp2"},
    {"legacy_120hz",
     "legacy MTi configured as the driver does (calibrated acc/gyr/mag float, sample counter, "
     "SetPeriod 960 = 120 Hz), acks, Configuration (the .mtb header), then 2 s of MTData; "
     "scenario paper:exp1"},
    {"legacy_raw_no_configuration",
     "legacy MTi in raw ADC mode (OutputMode 0x4000, sample counter) without a "
     "Configuration message: decoded with --output-mode 0x4000 --output-settings 1",
     0x4000, 1},
    {"mti100_noisy_line",
     "MTi-100 at 400 Hz as mti100_400hz, on a line with 1e-3 bit flips, 2 % dropped and 2 % "
     "truncated frames (emulator faults, seed 3): resynchronisation and loss counting"},
};

golden::MakeSession session_for(const Capture& c) {
  return [&c](SessionSink& sink) {
    SessionOptions options;
    if (c.mode != 0) {
      options.hints["output-mode"] = std::to_string(c.mode);
      options.hints["output-settings"] = std::to_string(c.settings);
    }
    return std::make_unique<XsensSession>(sink, options);
  };
}

// --- regeneration: drive the emulator as the driver would and keep what the device sent ---

Bytes generate(const Capture& c) {
  EmulatorConfig ec;
  ec.seed = 1;
  ec.model = std::string(c.name).rfind("legacy", 0) == 0 ? "mti-legacy" : "mti-100";
  ec.scenario = std::string(c.name) == "legacy_120hz"      ? "paper:exp1"
                : std::string(c.name) == "mti100_power_up" ? "static"
                                                           : "paper:exp2";
  if (std::string(c.name) == "mti100_noisy_line") {
    ec.faults.bit_flip_rate = 1e-3;
    ec.faults.drop_probability = 0.02;
    ec.faults.truncate_probability = 0.02;
    ec.faults.seed = 3;
  }
  auto e = XsensEmulator::create(ec);
  Bytes out, discard;
  std::int64_t now = 0;
  auto run = [&](std::int64_t until, Bytes& into) {
    e->advance(now, into);
    while (now < until) {
      now = std::min(until, std::max(now + 1, e->next_event_ns()));
      e->advance(now, into);
    }
  };
  auto host = [&](std::uint8_t m, const Bytes& payload) { e->on_host_bytes(make_frame(m, payload), now); };
  if (std::string(c.name) == "mti100_power_up") {
    run(3000 * kMs, out);
    return out;
  }
  run(10 * kMs, discard);  // WakeUp
  host(mid::kWakeUpAck, {});
  if (ec.model == "mti-100") {
    const std::vector<OutputEntry> entries = {{xdi::kPacketCounter, 0xFFFF}, {xdi::kSampleTimeFine, 0xFFFF},
                                              {xdi::kAcceleration, 400},     {xdi::kRateOfTurn, 400},
                                              {xdi::kMagneticField, 100},    {xdi::kStatusWord, 0xFFFF}};
    host(mid::kOutputConfiguration, serialize_output_configuration(entries));
  } else {
    Bytes mode, settings, period;
    put_u16(mode, c.mode != 0 ? c.mode : output_mode::kCalibrated);
    put_u32(settings, output_settings::kTimestampSampleCounter);
    put_u16(period, 960);
    host(mid::kOutputMode, mode);
    host(mid::kOutputSettings, settings);
    host(mid::kPeriod, period);
  }
  run(20 * kMs, c.mode != 0 ? discard : out);
  if (c.mode == 0) host(mid::kReqConfiguration, {});
  host(mid::kGoToMeasurement, {});
  run(2030 * kMs, out);
  return out;
}

void regenerate() {
  fs::create_directories(data_dir());
  const fs::path corpus = source_dir() / "tests/fuzz/corpus/fuzz_xsens_codec";
  fs::create_directories(corpus);
  const std::string date = golden::today();
  for (const Capture& c : kCaptures) {
    const Bytes bytes = generate(c);
    write_file(data_dir() / (std::string(c.name) + ".mtb"), std::string(bytes.begin(), bytes.end()));
    std::ostringstream header;
    header << "capture: " << c.name << ".mtb (raw Xbus bytes the device sent, no host bytes)\n"
           << "device: gaitd emulator, model "
           << (std::string(c.name).rfind("legacy", 0) == 0 ? "mti-legacy" : "mti-100") << ", seed 1 (firmware "
           << (std::string(c.name).rfind("legacy", 0) == 0 ? "2.8.1" : "1.8.2") << ")\n"
           << "setup: " << c.setup << "\n"
           << "generated: " << date << " by GAITD_REGENERATE_XSENS_GOLDEN=1 test_xsens_golden\n";
    write_file(data_dir() / (std::string(c.name) + ".txt"), header.str());
    golden::regenerate_decode(data_dir(), c.name, ".mtb", session_for(c));
    // Fuzz seed: [flags][mode][settings][split seed] + the first 3 kB of the capture.
    Bytes seed = {static_cast<std::uint8_t>(c.mode != 0 ? 1 : 0)};
    put_u16(seed, c.mode);
    put_u32(seed, c.settings);
    seed.push_back(static_cast<std::uint8_t>(bytes.size()));
    seed.insert(seed.end(), bytes.begin(),
                bytes.begin() + static_cast<std::ptrdiff_t>(std::min<std::size_t>(3000, bytes.size())));
    write_file(corpus / (std::string(c.name) + ".bin"), std::string(seed.begin(), seed.end()));
  }
}

TEST(XsensGolden, CapturesDecodeToTheirGoldenOutput) {
  if (const char* what = std::getenv("GAITD_REGENERATE_XSENS_GOLDEN")) {
    if (std::string(what) == "decodes") {
      for (const Capture& c : kCaptures) golden::regenerate_decode(data_dir(), c.name, ".mtb", session_for(c));
    } else {
      regenerate();
    }
  }
  for (const Capture& c : kCaptures) golden::expect_golden(data_dir(), c.name, ".mtb", session_for(c), 100);
}

}  // namespace
}  // namespace gaitd::drivers::xsens
