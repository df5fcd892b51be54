#pragma once
// Options shared by gaitctl's offline subcommands (decode, analyze): how a raw device stream is
// decoded without a handshake (DESIGN.md §4).
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/config.hpp"
#include "core/expected.hpp"
#include "daemon/offline/csv_feed.hpp"
#include "drivers/device_config.hpp"

namespace CLI {
class App;
}

namespace gaitd::gaitctl {

// The decode options of the families (--inquiry, --imu, --output-mode, …: drivers/registry.hpp
// DecodeOption), flag → value as given.
struct RawStreamOptions {
  std::map<std::string, std::string> hints;
};

void add_raw_stream_options(CLI::App& sub, RawStreamOptions& options);
// Exit code of an offline failure: 2 when an option would fix it (a missing --inquiry, the wrong
// --driver; the message names the flag), 3 when the input itself is unreadable or gives nothing.
int offline_exit_code(const Error& error);
// The options for a raw stream of `driver`, checked by its family. Errors name the flag (exit 2).
Expected<drivers::SessionOptions> session_options(const RawStreamOptions& options, std::string_view driver);

// --driver csv (docs/CSV_IMPORT.md): what the flags say; each overrides the sidecar's key of the
// same meaning (FILE.csv.toml, else FILE.toml, or --csv-config), which overrides what the header says.
struct CsvCliOptions {
  std::string config;  // --csv-config: the sidecar ("" = look next to the file)
  std::string name, time, time_unit, acc, acc_unit, gyro, gyro_unit, mag, mag_unit;
  double rate = 0.0;
  double range_g = 0.0;
  double resolution = 0.0, noise_density = 0.0, bandwidth = 0.0;
  std::string delimiter;
};
void add_csv_options(CLI::App& sub, CsvCliOptions& options);
// Errors name the flag or the sidecar key (exit 2), or the sidecar file (exit 3, kCorrupt/kIo).
Expected<offline::CsvOptions> csv_options(const CsvCliOptions& options, const std::string& input);

// The [pipeline] a capture was recorded with (its metadata's config.pipeline_toml), nullopt when
// it has none. Throws what parse_config throws on a bad table (an input error, exit 3).
std::optional<core::PipelineConfig> capture_pipeline(const std::string& metadata_json, const std::string& input);

// A progress bar on stderr, only when it is a terminal and the input is big enough to wait for.
struct Progress {
  bool enabled = false;
  void operator()(std::uint64_t position, std::uint64_t size) const;
  // On when stderr is a terminal, `size` is above 16 MiB and --no-progress was not given.
  static Progress for_input(std::uint64_t size, bool no_progress);
};

}  // namespace gaitd::gaitctl
