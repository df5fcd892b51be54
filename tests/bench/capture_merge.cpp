// capture_merge OUT.gaitcap IN1.gaitcap IN2.gaitcap …
// Merges single-device captures (gaitctl simulate --output) into one multi-device capture, records
// interleaved by host time as a recorder watching all devices at once would have written them.
// Input i's device records become device i. The analysis throughput benchmark uses it to build the
// "one-hour, three-device capture" of issue 5 §7 from three simulated sessions; it streams (one
// record per input in memory), so an hour's capture costs no more memory than a minute's.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/clock.hpp"
#include "proto/capture/reader.hpp"
#include "proto/capture/records.hpp"
#include "proto/capture/writer.hpp"

namespace cap = gaitd::proto::capture;

namespace {

// One input with its current record copied out (the reader's view is only valid until next()).
struct Input {
  std::optional<cap::CaptureSequence> sequence;
  std::string path;
  bool has = false;
  cap::RecordType type = cap::RecordType::kNote;
  std::int64_t host_ns = 0;
  std::vector<std::uint8_t> payload;
  std::uint64_t records = 0;

  void advance() {
    cap::RecordView view;
    while (sequence->next(view)) {
      // End records belong to each input file; the merged file gets its own on close.
      if (view.type() == cap::RecordType::kEnd) continue;
      type = view.type();
      host_ns = view.host_ns;
      payload.assign(view.payload.begin(), view.payload.end());
      has = true;
      ++records;
      return;
    }
    has = false;
  }
};

int fail(const std::string& message) {
  std::fprintf(stderr, "capture_merge: %s\n", message.c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: capture_merge OUT.gaitcap IN.gaitcap…\n");
    return 2;
  }
  std::vector<Input> inputs(static_cast<std::size_t>(argc - 2));
  nlohmann::json devices = nlohmann::json::array();
  std::string config_json = "{}";
  for (std::size_t i = 0; i < inputs.size(); ++i) {
    inputs[i].path = argv[i + 2];
    auto sequence = cap::CaptureSequence::open(inputs[i].path);
    if (!sequence) return fail(sequence.error().message);
    const auto meta = nlohmann::json::parse(sequence->first_header().metadata_json, nullptr, false);
    // Keep the first input's configuration (gaitctl analyze re-runs with its pipeline settings).
    if (i == 0 && meta.is_object() && meta.contains("config")) config_json = meta["config"].dump();
    if (meta.is_object() && meta.contains("devices") && meta["devices"].is_array())
      for (auto device : meta["devices"]) {
        device["index"] = i;
        devices.push_back(device);
      }
    inputs[i].sequence.emplace(std::move(*sequence));
    inputs[i].advance();
  }

  const std::filesystem::path out(argv[1]);
  cap::WriterOptions wo;
  wo.directory = out.has_parent_path() ? out.parent_path() : std::filesystem::path(".");
  wo.base_name = out.extension() == ".gaitcap" ? out.stem().string() : out.filename().string();
  wo.sync_ns = -1;  // a benchmark input, not a crash-safe recording: sync at close only
  wo.buffer_bytes = 1 << 20;
  cap::CaptureMetadata meta;
  meta.release = "capture_merge";
  meta.host = "bench";
  meta.name = wo.base_name;
  meta.start = std::chrono::system_clock::now();
  meta.devices_json = devices.dump();
  meta.config_json = config_json;
  auto writer = cap::CaptureWriter::create(wo, meta, gaitd::core::SteadyClock::instance());
  if (!writer) return fail(writer.error().message);

  std::uint64_t written = 0;
  while (true) {
    Input* next = nullptr;
    std::uint16_t device = 0;
    for (std::size_t i = 0; i < inputs.size(); ++i)
      if (inputs[i].has && (next == nullptr || inputs[i].host_ns < next->host_ns)) {
        next = &inputs[i];
        device = static_cast<std::uint16_t>(i);
      }
    if (next == nullptr) break;
    gaitd::Expected<void> appended;
    if (next->type == cap::RecordType::kDeviceAdded) {
      auto record = cap::decode_device_added(next->payload);
      if (!record) return fail(next->path + ": " + record.error().message);
      record->index = device;
      appended = (*writer)->device_added(*record, next->host_ns);
    } else if (next->type == cap::RecordType::kNote || next->type == cap::RecordType::kMark ||
               next->type == cap::RecordType::kCalibration) {
      appended = (*writer)->append(next->type, cap::kNoDevice, next->host_ns, next->payload);
    } else {
      appended = (*writer)->append(next->type, device, next->host_ns, next->payload);
    }
    if (!appended) return fail(appended.error().message);
    ++written;
    next->advance();
  }
  for (const Input& in : inputs)
    if (auto status = in.sequence->status(); !status) return fail(status.error().message);
  if (auto closed = (*writer)->close(); !closed) return fail(closed.error().message);
  std::fprintf(stderr, "capture_merge: %s: %llu records from %zu captures\n", (*writer)->stats().file.c_str(),
               static_cast<unsigned long long>(written), inputs.size());
  return 0;
}
