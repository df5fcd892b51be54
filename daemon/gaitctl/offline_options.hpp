#pragma once
// Options shared by gaitctl's offline subcommands (decode, analyze): how a raw device stream is
// decoded without a handshake (DESIGN.md §4).
#include <optional>
#include <string>

#include "core/expected.hpp"
#include "drivers/device_config.hpp"

namespace CLI {
class App;
}

namespace gaitd::gaitctl {

struct RawStreamOptions {
  std::string inquiry;      // --inquiry HEX (Shimmer3)
  std::string imu;          // --imu lsm303dlhc|lsm303ahtr (Shimmer3)
  int timestamp_bytes = 0;  // --timestamp-bytes 2|3 (Shimmer3), 0 = from the stream
  std::string output_mode;  // --output-mode (Xsens legacy MTData), decimal or 0x hex
  std::string output_settings;
};

void add_raw_stream_options(CLI::App& sub, RawStreamOptions& options);
// Errors name the flag (exit 2).
Expected<drivers::SessionOptions> session_options(const RawStreamOptions& options);

}  // namespace gaitd::gaitctl
