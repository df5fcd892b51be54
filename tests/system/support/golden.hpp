#pragma once
// Golden replay files (tests/data/golden/README.md): a capture and its `.chk` — the capture's size
// and CRC-32C, then what `gaitd --replay CAPTURE --speed max` sends a client watching DISTANCE,
// SEGMENT and MARK, minus `time`. Shared by the test, which compares, and by the regen_golden tool,
// which is the only thing that writes them.
#include <fstream>
#include <iterator>

#include "proto/capture/format.hpp"
#include "tests/system/support/system_support.hpp"

namespace gaitd::system_test {

inline constexpr const char* kGoldenClasses = R"(["DISTANCE","SEGMENT","MARK","DEVICE"])";

inline std::vector<std::uint8_t> read_bytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::vector<std::uint8_t>(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// "# capture NAME bytes N crc32c XXXXXXXX": ties the .chk to the exact capture it came from.
inline std::string golden_header(const std::filesystem::path& capture) {
  const auto bytes = read_bytes(capture);
  char crc[16];
  std::snprintf(crc, sizeof crc, "%08x", proto::capture::crc32c(bytes));
  return "# capture " + capture.filename().string() + " bytes " + std::to_string(bytes.size()) + " crc32c " + crc;
}

// The objects a replay produced, in the order the golden file keeps: every stream's objects in the
// order that stream produced them, streams in name order, then the MARKs. Objects of different
// streams come from different points of the pipeline thread's loop and the replay thread, so their
// interleaving is not part of the contract; within a stream the order is.
inline std::vector<std::string> golden_lines(const std::vector<std::string>& received) {
  std::vector<std::pair<std::string, std::string>> keyed;
  for (const auto& line : received) {
    const std::string cls = class_of(line);
    if (cls != "DISTANCE" && cls != "SEGMENT" && cls != "MARK") continue;
    const Json j = Json::parse(line);
    const std::string key = cls == "MARK" ? "~mark" : j.value("stream", "");
    keyed.emplace_back(key, strip_time(line));
  }
  std::stable_sort(keyed.begin(), keyed.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<std::string> out;
  for (auto& [k, l] : keyed) out.push_back(std::move(l));
  return out;
}

// Replays `capture` at --speed max in a gaitd of its own under `dir` and returns what a watching
// client received (raw lines), with gaitd's exit code after SIGTERM.
struct ReplayRun {
  ReplayOutput output;
  int exit_code = -1;
  std::string log;
};

inline ReplayRun replay_capture(const std::filesystem::path& dir, const std::filesystem::path& capture,
                                const std::string& classes = kGoldenClasses) {
  std::filesystem::create_directories(dir);
  ReplayRun run;
  Gaitd gaitd(dir, {"--replay", capture.string(), "--speed", "max"});
  if (!gaitd.ready()) {
    ADD_FAILURE() << "gaitd --replay did not start: " << gaitd.log();
    return run;
  }
  LineClient client = gaitd.connect();
  run.output = watch_replay(client, classes);
  run.exit_code = gaitd.stop();
  run.log = gaitd.log();
  return run;
}

}  // namespace gaitd::system_test
