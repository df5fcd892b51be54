#pragma once
// The boundary between the service shell (server, App) and what produces data: the device
// manager, pipeline host, recorder and replay source. App owns one Backend (or none: then gaitd
// serves VERSION, ping, stats and an empty device list).
//
// Threads: start(), stop(), handle() and the snapshot calls run on the server thread, except
// handle() for record start and stop, which runs on the server's worker thread (it may wait on the
// disk; Server::handle_deferred), one at a time. The backend publishes from its own threads through
// EventSink, which is thread-safe and never blocks: the pipelines' events from whichever thread runs
// them (a device thread or the pipeline thread, core::EngineOutput), each put straight into the
// server's one hand-off with enqueue() and one wake() per batch; DEVICE from device threads, RECORD
// from the recorder, MARK from handle() or the replay thread, with publish().
#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/expected.hpp"
#include "core/result.hpp"
#include "proto/messages/classes.hpp"
#include "proto/messages/request.hpp"
#include "proto/messages/state.hpp"

namespace gaitd::daemon {

struct DaemonConfig;
struct RunOptions;

// A closed segment's profile, owned, so each client can receive its own decimation
// (watch "profile": N). Encoded on the server thread with proto::encode_segment.
struct SegmentProfileData {
  core::SegmentEventInfo event;
  std::optional<proto::WallTime> time;
  double t0 = 0.0;
  double dt = 0.0;
  std::vector<double> acc;
  std::vector<double> velocity;
  std::vector<double> position;
  std::size_t rest_window = 0;  // proto::SegmentProfile's rest fields, along the axis
  std::size_t rest_before = 0;
  double rest_before_mean = 0.0;
  std::size_t rest_after = 0;
  double rest_after_mean = 0.0;
};

// One object for the clients, encoded once by its producer (proto/messages/encode.hpp).
struct Event {
  proto::ServerClass cls = proto::ServerClass::kDistance;
  // The stream the object belongs to (CALIBRATION, SEGMENT, DISTANCE, SAMPLE), matched against each
  // client's watch globs.
  std::string stream;
  std::string line;  // the complete line, '\n' included
  // SEGMENT closed only (may be null): clients watching with a profile get it re-encoded.
  std::shared_ptr<const SegmentProfileData> profile;
  // MARK: sent to a client if any of these streams is selected (PROTOCOL.md "watch").
  // With both `stream` and `streams` empty (DEVICE, RECORD) every client watching the class gets it.
  std::vector<std::string> streams;
  // CALIBRATION: the result's kind and outcome, so the server can also send it to the client that
  // asked for the calibration until that client has its successful result (PROTOCOL.md calibrate).
  bool calibration_ofi = false;
  bool calibration_ok = false;
};

class EventSink {
 public:
  virtual ~EventSink() = default;
  // Thread-safe, lock-free, never blocks. False when the event was dropped because the hand-off
  // to the server thread is full or the server stopped; the sink counts drops (STATS, log), the
  // caller may count them too (PipelineCounters::dropped_results).
  virtual bool publish(Event event) = 0;
  // As publish(), without waking the server thread: for a producer that publishes a batch and then
  // calls wake() once (the pipeline's output, EngineOutput::flush). Thread-safe, never blocks.
  virtual bool enqueue(Event event) { return publish(std::move(event)); }
  virtual void wake() {}
  // Thread-safe: whether any client watches this class now. Lets the pipeline skip building
  // SAMPLE lines nobody reads.
  virtual bool watched(proto::ServerClass cls) const = 0;
  // Thread-safe: whether any client wants SEGMENT profiles (watch "profile"). Computing one costs a
  // second estimate on the closing sample, before its DISTANCE goes out, so it is done only then.
  virtual bool profiles_watched() const { return watched(proto::ServerClass::kSegment); }
};

// What a backend command produced, typed, so that the server acts on it without reading the reply
// back: the reply line, or an error that the server encodes as the request's ERROR (with the
// request's id and cmd, proto::encode_error), and what the server does besides sending the line.
struct BackendReply {
  struct Failure {
    proto::ErrorCode code = proto::ErrorCode::kFailed;
    std::string message;
  };
  std::string line;              // the reply object as encoded (proto/messages/encode.hpp); empty on error
  std::optional<Failure> error;  // set: the command failed, `line` is not sent
  // CALIBRATE accepted: the streams the calibration started on. The requester is sent their
  // CALIBRATION results too, watching or not, until each has its successful one (PROTOCOL.md
  // calibrate).
  std::vector<std::string> calibrating;

  static BackendReply ok(std::string line) {
    BackendReply r;
    r.line = std::move(line);
    return r;
  }
  static BackendReply failed(proto::ErrorCode code, std::string message) {
    BackendReply r;
    r.error = Failure{code, std::move(message)};
    return r;
  }
};

// Counts the server's STATUS= line and logs use.
struct BackendSummary {
  std::size_t devices = 0;
  std::size_t streaming = 0;  // devices in DeviceStatus::kStreaming
  std::size_t streams = 0;
  bool recording = false;
};

class Backend {
 public:
  virtual ~Backend() = default;
  // Starts devices, pipeline and recorder; keeps `sink` until stop(). An error aborts start-up
  // (gaitd exits 1 with the message).
  virtual Expected<void> start(EventSink& sink) = 0;
  // Stops and joins everything; no publish() after it returns. Idempotent.
  virtual void stop() = 0;
  // devices, mark, calibrate and record requests (watch, stats and ping are the server's): the one
  // reply for the client, or the failure the server turns into its ERROR line. Must not block for
  // long (record start and stop excepted: they run on the worker thread).
  virtual BackendReply handle(const proto::Request& request) = 0;
  // Names of the streams that exist now (WATCH "matched", mark/calibrate selection).
  virtual std::vector<std::string> stream_names() const = 0;
  // Adds the device and pipeline counters to a STATS reply.
  virtual void fill_stats(proto::StatsState& stats) const = 0;
  virtual BackendSummary summary() const = 0;
  // A client started watching (server thread). A replay waits for the first one, so that nothing it
  // serves is published to nobody (a --speed max replay would otherwise be over before anyone connects).
  virtual void client_watching() {}
  // The input the backend read turned out unreadable or corrupt (a replayed capture damaged past its
  // header): gaitd exits 3 with this message once stopped (DESIGN.md §4). Thread-safe.
  virtual std::optional<Error> input_error() const { return std::nullopt; }
};

// Exit code for an error that made start-up fail: 3 when the input file is unreadable or corrupt
// (a capture given to --replay), 1 for any other runtime failure (DESIGN.md §4).
int startup_exit_code(const Error& error, bool replay);

// The backend for this run, built from the configuration and the command line (--simulate,
// --replay, --record, [[device]] tables). nullptr when there is nothing to run: no device
// configured and neither --simulate nor --replay given. Defined in backend_factory.cpp.
Expected<std::unique_ptr<Backend>> make_backend(const DaemonConfig& config, const RunOptions& options);

}  // namespace gaitd::daemon
