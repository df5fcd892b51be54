#include "daemon/gaitd/daemon_backend.hpp"

#include <algorithm>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include "core/clock.hpp"
#include "daemon/config/export.hpp"
#include "daemon/offline/simulate.hpp"
#include "gaitd_version.hpp"
#include "proto/messages/encode.hpp"

namespace gaitd::daemon {
namespace {

proto::WallTime now() {
  return std::chrono::system_clock::now();
}

std::string host_name() {
  char buf[256] = {};
  if (::gethostname(buf, sizeof buf - 1) != 0) return "localhost";
  return buf;
}

std::string env(const char* name) {
  const char* v = std::getenv(name);
  return v != nullptr ? v : "";
}

// Where emulators put their stable port links: the service's runtime directory, else the user's.
std::string runtime_directory() {
  std::string dir = env("RUNTIME_DIRECTORY");
  if (dir.empty()) {
    const std::string xdg = env("XDG_RUNTIME_DIR");
    dir = xdg.empty() ? "/tmp/gaitd-" + std::to_string(::getuid()) : xdg + "/gaitd";
  }
  dir = dir.substr(0, dir.find(':'));  // systemd may list several
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  return dir;
}

proto::DeviceStatus proto_status(DeviceState s) {
  switch (s) {
    case DeviceState::kConnected:
      return proto::DeviceStatus::kConnected;
    case DeviceState::kConfiguring:
      return proto::DeviceStatus::kConfiguring;
    case DeviceState::kStreaming:
      return proto::DeviceStatus::kStreaming;
    case DeviceState::kLost:
      return proto::DeviceStatus::kLost;
    case DeviceState::kReconnecting:
      return proto::DeviceStatus::kReconnecting;
    case DeviceState::kStopped:
      return proto::DeviceStatus::kLost;
  }
  return proto::DeviceStatus::kLost;
}

}  // namespace

DaemonBackend::DaemonBackend(DaemonConfig config, RunOptions options)
    : config_(std::move(config)), options_(std::move(options)) {
  // The built-in walker's feet: one segment per stride, distances along the direction of travel.
  if (config_.devices.empty() && options_.simulate && offline::walk_scenario(*options_.simulate)) {
    config_.pipeline.segmentation.mode = core::SegmentationMode::kGait;
    config_.pipeline.axis = core::Axis::kTravel;
  }
}

DaemonBackend::~DaemonBackend() {
  stop();
}

Expected<void> DaemonBackend::start(EventSink& sink) {
  sink_ = &sink;
  core::PipelineEngine::Options engine_options;
  engine_options.segment_observer = [this](core::StreamId id, const core::SegmentResult& r,
                                           std::span<const core::Vec3> acc,
                                           const core::EstimatorParams& p) { on_segment(id, r, acc, p); };
  engine_options.output = this;
  engine_ = std::make_unique<core::PipelineEngine>(config_.pipeline, engine_options);
  engine_->start();

  if (options_.replay) {
    const double speed = options_.speed_max ? 0.0 : options_.speed.value_or(1.0);
    auto replay = ReplaySource::open(*options_.replay, speed, *engine_, *this, core::SteadyClock::instance(),
                                     // An item's events are in the server's queue before the
                                     // engine counts the item (EngineOutput, items_ release).
                                     [this](std::uint64_t pushed) { return engine_->counters().items >= pushed; });
    if (!replay) return replay.error();
    replay_ = std::move(*replay);
    replay_->start();
  } else {
    std::vector<drivers::DeviceConfig> devices = config_.devices;
    if (devices.empty() && options_.simulate) devices = offline::simulated_devices(*options_.simulate);

    RecorderOptions ro;
    // --record DIR overrides [capture] directory (DESIGN.md §4).
    ro.directory = options_.record ? std::filesystem::path(*options_.record)
                                   : std::filesystem::path(daemon::capture_directory(config_.capture));
    ro.file_template = config_.capture.file_template;
    ro.rotate_bytes = config_.capture.rotate_size_mib << 20;
    ro.rotate_ns = static_cast<std::int64_t>(config_.capture.rotate_interval_s * 1e9);
    ro.sync_ns = static_cast<std::int64_t>(config_.capture.flush_interval_s * 1e9);
    ro.release = kRelease;
    ro.host = host_name();
    nlohmann::json meta;
    meta["pipeline_toml"] = export_pipeline_toml(config_.pipeline);
    ro.config_json = meta.dump();
    recorder_ = std::make_unique<Recorder>(
        std::move(ro), core::SteadyClock::instance(), [this](const proto::RecordState& state) {
          if (sink_ != nullptr)
            sink_->publish(Event{proto::ServerClass::kRecord, "", proto::encode_record(state, {}, now()), nullptr, {}});
        });
    DeviceManagerOptions dmo;
    dmo.runtime_dir = runtime_directory();
    devices_ = std::make_unique<DeviceManager>(*engine_, *this, recorder_.get(), core::SteadyClock::instance(), dmo);
    for (std::size_t i = 0; i < devices.size(); ++i) {
      proto::capture::DeviceRecord record;
      record.index = static_cast<std::uint16_t>(i);
      record.driver = devices[i].driver;
      record.port = devices[i].port;
      record.name = devices[i].name;
      recorder_->register_device(record);
    }
    if (options_.record || config_.capture.always_on) {
      if (auto started = recorder_->start(""); !started) return started.error();
    }
    for (const auto& device : devices) {
      if (auto added = devices_->add(device); !added) return added.error();
    }
  }
  housekeeping_ = std::thread([this] { housekeeping(); });
  return {};
}

void DaemonBackend::stop() {
  stop_.store(true);
  housekeeping_wake_.notify_all();
  if (housekeeping_.joinable()) housekeeping_.join();
  if (replay_) replay_->stop();
  if (devices_) devices_->stop();
  if (recorder_) recorder_->stop();
  if (engine_) engine_->stop();  // drains: the last segments are still published
  sink_ = nullptr;
}

void DaemonBackend::housekeeping() {
  // Turning SAMPLE output on only while somebody watches keeps the pipeline from building lines
  // nobody reads; checked a few times a second (no per-sample cost).
  std::unique_lock lock(housekeeping_mutex_);
  while (!stop_.load()) {
    housekeeping_wake_.wait_for(lock, std::chrono::milliseconds(200), [this] { return stop_.load(); });
    if (stop_.load() || sink_ == nullptr || !engine_) break;
    const bool want = sink_->watched(proto::ServerClass::kSample);
    if (want != sample_output_.exchange(want)) {
      std::size_t count = 0;
      {
        std::lock_guard state_lock(mutex_);
        count = streams_.size();
      }
      for (std::size_t id = 0; id < count; ++id)
        engine_->set_sample_decimation(static_cast<core::StreamId>(id), want ? 1 : 0);
    }
  }
}

std::string DaemonBackend::stream_name(core::StreamId id) const {
  std::lock_guard lock(mutex_);
  return id < streams_.size() ? streams_[id] : "stream" + std::to_string(id);
}

void DaemonBackend::on_stream_added(core::StreamId id, const core::StreamInfo& info) {
  {
    std::lock_guard lock(mutex_);
    if (streams_.size() <= id) streams_.resize(id + 1u);
    streams_[id] = info.name;
    proto::StreamDescription& d = descriptions_[info.name];
    d.name = info.name;
    d.sensor = info.accel.model;
    d.rate_hz = info.accel.rate_hz;
    d.range = info.accel.range;
    d.factory_calibration = info.accel_cal.from_device;
  }
  if (sample_output_.load() && engine_) engine_->set_sample_decimation(id, 1);
}

void DaemonBackend::client_watching() {
  if (replay_) replay_->release();
}

std::optional<Error> DaemonBackend::input_error() const {
  return replay_ ? replay_->damage() : std::nullopt;
}

void DaemonBackend::on_replayed_mark(const proto::MarkInfo& mark) {
  if (sink_ != nullptr)
    sink_->publish(Event{proto::ServerClass::kMark, "", proto::encode_mark(mark, {}, now()), nullptr, mark.streams});
}

void DaemonBackend::on_device_status(const DeviceStatus& status) {
  if (sink_ != nullptr)
    sink_->publish(
        Event{proto::ServerClass::kDevice, "", proto::encode_device(device_state(status), now()), nullptr, {}});
}

std::vector<DeviceStatus> DaemonBackend::device_status() const {
  if (devices_) return devices_->status();
  if (replay_) return replay_->status();
  return {};
}

proto::DeviceState DaemonBackend::device_state(const DeviceStatus& s) const {
  proto::DeviceState d;
  d.device = s.name;
  d.driver = s.driver;
  d.port = s.port;
  // port = "auto": which port it picked is what the user needs to know, while it holds one.
  const bool holding =
      s.state == DeviceState::kConnected || s.state == DeviceState::kConfiguring || s.state == DeviceState::kStreaming;
  if (s.port == "auto" && holding && !s.path.empty()) d.port = s.path;
  d.status = proto_status(s.state);
  d.product = s.info.product;
  d.firmware = s.info.firmware;
  d.hardware = s.info.hardware;
  const bool failed =
      s.state == DeviceState::kLost || s.state == DeviceState::kReconnecting || s.state == DeviceState::kStopped;
  if (failed) d.message = s.last_error;
  // What is left of the wait when the object is built (DEVICES may ask long after the change).
  if (s.state == DeviceState::kReconnecting)
    d.retry_in =
        static_cast<double>(std::max<std::int64_t>(0, s.retry_at_ns - core::SteadyClock::instance().now_ns())) * 1e-9;
  d.reconnects = s.connects > 0 ? static_cast<std::uint32_t>(s.connects - 1) : 0;
  std::lock_guard lock(mutex_);
  for (const std::string& name : s.streams) {
    auto it = descriptions_.find(name);
    proto::StreamDescription stream;
    stream.name = name;
    d.streams.push_back(it != descriptions_.end() ? it->second : stream);
  }
  return d;
}

void DaemonBackend::on_segment(core::StreamId id, const core::SegmentResult& r, std::span<const core::Vec3> acc,
                               const core::EstimatorParams& params) {
  // Profiles only while somebody asks for them (a per-segment allocation, never per sample, and a
  // second estimate before the DISTANCE goes out); SEGMENT watchers without "profile" need none.
  if (sink_ == nullptr || !sink_->profiles_watched() || acc.empty()) return;
  auto data = std::make_shared<SegmentProfileData>();
  data->t0 = r.t_start;
  data->dt = params.fs > 0.0 ? 1.0 / params.fs : 0.0;
  data->acc.reserve(acc.size());
  for (const auto& a : acc) data->acc.push_back(core::along_axis(r.axis, r.travel, a));
  const core::RestContext& context = params.rest_context;
  data->rest_window = params.rest_window;
  data->rest_before = context.before;
  data->rest_before_mean = context.before > 0 ? core::along_axis(r.axis, r.travel, context.before_mean) : 0.0;
  data->rest_after = context.after;
  data->rest_after_mean = context.after > 0 ? core::along_axis(r.axis, r.travel, context.after_mean) : 0.0;
  const core::MethodEstimate& primary = r.estimates[static_cast<std::size_t>(r.primary)];
  if (primary.present && primary.finite) {
    if (profile_workspace_.capacity() < acc.size()) profile_workspace_.reserve(acc.size());
    profile_buffer_.resize(acc.size());
    core::EstimatorParams p = params;
    if (r.primary == core::Method::kOfi) p.ofi_fc = primary.ofi_fc;
    if (core::estimate(r.primary, acc, p, profile_workspace_, profile_buffer_)) {
      data->position.reserve(acc.size());
      data->velocity.reserve(acc.size());
      // Velocity from the displacement by inverting the final trapezoid step exactly (v[0] = 0).
      double v = 0.0;
      for (std::size_t k = 0; k < acc.size(); ++k) {
        const double x = core::along_axis(r.axis, r.travel, profile_buffer_[k]);
        data->position.push_back(x);
        if (k > 0) v = 2.0 * (x - data->position[k - 1]) / data->dt - v;
        data->velocity.push_back(v);
      }
    }
  }
  pending_profiles_[id] = std::move(data);
}

std::optional<std::string> DaemonBackend::calibration_running(const DeviceManager::StreamFilter& select,
                                                              bool ofi) const {
  std::lock_guard lock(mutex_);
  for (const auto& [name, kind] : calibrating_)
    if (kind == ofi && select(name)) return name;
  return std::nullopt;
}

void DaemonBackend::calibration_started(const std::vector<std::string>& streams, bool ofi) {
  std::lock_guard lock(mutex_);
  for (const std::string& name : streams) {
    // An OFI request also restarts the orientation window (StreamPipeline::process_command). With
    // `ofi.fc` fixed, or OFI not among the methods, no OFI search runs: no result would end it.
    calibrating_.emplace(name, false);
    if (ofi && !config_.pipeline.ofi.fc && config_.pipeline.methods.contains(core::Method::kOfi))
      calibrating_.emplace(name, true);
  }
}

void DaemonBackend::calibration_done(const std::string& stream, bool ofi, bool ok) {
  // A refusal (not at rest) is retried by the stream until it succeeds: still running.
  if (!ok) return;
  std::lock_guard lock(mutex_);
  calibrating_.erase({stream, ofi});
  if (auto it = descriptions_.find(stream); !ofi && it != descriptions_.end()) it->second.calibrated = true;
}

bool DaemonBackend::publish(const core::PipelineEvent& event) {
  EventSink* sink = sink_;
  if (sink == nullptr) return false;
  // enqueue, not publish: flush() wakes the server once for the batch.
  return std::visit(
      [&](const auto& e) -> bool {
        using T = std::decay_t<decltype(e)>;
        if constexpr (std::is_same_v<T, core::SegmentResult>) {
          const std::string name = stream_name(e.stream);
          return sink->enqueue(
              Event{proto::ServerClass::kDistance, name, proto::encode_distance(e, name, now()), nullptr, {}});
        } else if constexpr (std::is_same_v<T, core::SegmentEventInfo>) {
          const std::string name = stream_name(e.stream);
          std::shared_ptr<SegmentProfileData> profile;
          if (e.state == core::SegmentState::kClosed) {
            // on_segment ran for this segment just before its DISTANCE and SEGMENT were emitted.
            auto it = pending_profiles_.find(e.stream);
            if (it != pending_profiles_.end()) {
              profile = std::move(it->second);
              pending_profiles_.erase(it);
              if (profile) profile->event = e;
            }
          }
          const proto::WallTime time = now();
          if (profile) profile->time = time;  // the same `time` with or without a profile
          return sink->enqueue(Event{proto::ServerClass::kSegment,
                                     name,
                                     proto::encode_segment(e, name, nullptr, 0, time),
                                     std::move(profile),
                                     {}});
        } else if constexpr (std::is_same_v<T, core::CalibrationResult>) {
          const std::string name = stream_name(e.stream);
          const bool ofi = e.kind == core::CalibrationKind::kOfi;
          const bool queued = sink->enqueue(Event{proto::ServerClass::kCalibration,
                                                  name,
                                                  proto::encode_calibration(e, name, now()),
                                                  nullptr,
                                                  {},
                                                  ofi,
                                                  e.ok});
          // The CALIBRATION itself announces the change of `calibrated`: a DEVICE of its own, from
          // this thread, would interleave with the device (or replay) thread's DEVICE objects in a
          // different order on every replay.
          calibration_done(name, ofi, e.ok);
          return queued;
        } else if constexpr (std::is_same_v<T, core::BoutResult>) {
          const std::string name = stream_name(e.stream);
          return sink->enqueue(Event{proto::ServerClass::kBout, name, proto::encode_bout(e, name, now()), nullptr, {}});
        } else if constexpr (std::is_same_v<T, core::StreamStateEvent>) {
          if (recorder_) recorder_->stream_state(stream_name(e.stream), e.seed);
          return true;
        } else if constexpr (std::is_same_v<T, core::SampleEvent>) {
          const std::string name = stream_name(e.stream);
          return sink->enqueue(
              Event{proto::ServerClass::kSample, name, proto::encode_sample(e.sample, name, e.host), nullptr, {}});
        } else {
          // MarkEvent: a mark's MARK object goes out when it is requested (handle) or replayed
          // (on_replayed_mark); the pipeline's echo of it carries nothing for the clients.
          return true;
        }
      },
      event);
}

void DaemonBackend::flush() {
  if (EventSink* sink = sink_; sink != nullptr) sink->wake();
}

BackendReply DaemonBackend::handle(const proto::Request& request) {
  return std::visit(
      [&](const auto& body) -> BackendReply {
        using T = std::decay_t<decltype(body)>;
        if constexpr (std::is_same_v<T, proto::DevicesRequest>) {
          std::vector<proto::DeviceState> states;
          for (const auto& s : device_status()) states.push_back(device_state(s));
          return BackendReply::ok(proto::encode_devices(states, request.id, now()));
        } else if constexpr (std::is_same_v<T, proto::MarkRequest>) {
          if (!devices_)
            return BackendReply::failed(proto::ErrorCode::kFailed, "a replay takes its marks from the capture");
          std::uint32_t id = 0;
          {
            std::lock_guard lock(mutex_);
            id = ++mark_id_;
          }
          auto reached = devices_->mark([&](std::string_view s) { return body.streams.matches(s); }, id, body.label);
          if (reached.empty()) return BackendReply::failed(proto::ErrorCode::kNoStream, "no streaming stream matches");
          // The host time of the request: the device threads put the mark into their byte streams
          // (and the capture) a read later.
          proto::MarkInfo info{body.label, reached, core::SteadyClock::instance().now_ns()};
          sink_->publish(
              Event{proto::ServerClass::kMark, "", proto::encode_mark(info, {}, now()), nullptr, info.streams});
          return BackendReply::ok(proto::encode_mark(info, request.id, now()));
        } else if constexpr (std::is_same_v<T, proto::CalibrateRequest>) {
          if (!devices_)
            return BackendReply::failed(proto::ErrorCode::kFailed, "a replay takes its calibrations from the capture");
          const auto selected = [&](std::string_view s) { return body.streams.matches(s); };
          // A second request would silently restart the first one's window: refuse it instead.
          // (Requests other than record run one at a time on the server thread.)
          if (auto running = calibration_running(selected, body.ofi))
            return BackendReply::failed(proto::ErrorCode::kBusy, std::string(body.ofi ? "an OFI" : "an orientation") +
                                                                     " calibration is already running on " + *running);
          auto reached = devices_->calibrate(selected, body.ofi);
          if (reached.empty()) return BackendReply::failed(proto::ErrorCode::kNoStream, "no streaming stream matches");
          calibration_started(reached, body.ofi);
          BackendReply reply =
              BackendReply::ok(proto::encode_calibrate(proto::CalibrateInfo{body.ofi, reached}, request.id));
          reply.calibrating = std::move(reached);
          return reply;
        } else if constexpr (std::is_same_v<T, proto::RecordRequest>) {
          if (!recorder_) return BackendReply::failed(proto::ErrorCode::kFailed, "a replay does not record");
          switch (body.action) {
            case proto::RecordAction::kStart: {
              auto started = recorder_->start(body.name);
              if (!started)
                return BackendReply::failed(
                    started.error().code == Errc::kBusy ? proto::ErrorCode::kBusy : proto::ErrorCode::kFailed,
                    started.error().message);
              // Every streaming stream's state at a point of its device's byte stream goes into the
              // capture (stream_state), so that a replay resumes there rather than from the motion
              // the recording may start in (issue 13; proto/CAPTURE.md "Stream state").
              if (devices_) devices_->snapshot();
              return BackendReply::ok(proto::encode_record(*started, request.id, now()));
            }
            case proto::RecordAction::kStop:
              return BackendReply::ok(proto::encode_record(recorder_->stop(), request.id, now()));
            case proto::RecordAction::kStatus:
              return BackendReply::ok(proto::encode_record(recorder_->state(), request.id, now()));
          }
          return BackendReply::failed(proto::ErrorCode::kBadArg, "unknown record action");
        } else {
          return BackendReply::failed(proto::ErrorCode::kFailed, "not a backend command");
        }
      },
      request.body);
}

std::vector<std::string> DaemonBackend::stream_names() const {
  std::lock_guard lock(mutex_);
  return streams_;
}

void DaemonBackend::fill_stats(proto::StatsState& stats) const {
  for (const auto& s : device_status()) {
    proto::DeviceCounters c;
    c.device = s.name;
    c.bytes_in = s.bytes_in != 0 ? s.bytes_in : s.stats.bytes;
    c.bytes_out = s.bytes_out;
    c.frames = s.stats.frames;
    c.bad_frames = s.stats.bad_checksum;
    c.bad_length = s.stats.bad_length;
    c.resyncs = s.stats.resyncs;
    c.rejected_bytes = s.stats.rejected_bytes;
    c.samples = s.stats.samples;
    c.lost_samples = s.stats.lost_samples;
    c.dropped_samples = s.dropped_samples;
    c.device_errors = s.stats.device_errors;
    c.unknown_frames = s.stats.unknown;
    c.reconnects = s.connects > 0 ? s.connects - 1 : 0;
    stats.devices.push_back(c);
  }
  if (engine_) {
    proto::PipelineCounters p;
    const auto ec = engine_->counters();
    std::size_t count = 0;
    {
      std::lock_guard lock(mutex_);
      count = streams_.size();
    }
    for (std::size_t id = 0; id < count; ++id) {
      const auto sc = engine_->stream_counters(static_cast<core::StreamId>(id));
      p.samples += sc.samples;
      p.segments += sc.segments;
      p.discarded_segments += sc.discarded;
    }
    p.dropped_results = ec.dropped_events;
    stats.pipeline = p;
  }
}

BackendSummary DaemonBackend::summary() const {
  BackendSummary s;
  const auto devices = device_status();
  s.devices = devices.size();
  for (const auto& d : devices) s.streaming += d.state == DeviceState::kStreaming ? 1 : 0;
  {
    std::lock_guard lock(mutex_);
    s.streams = streams_.size();
  }
  s.recording = recorder_ && recorder_->recording();
  return s;
}

}  // namespace gaitd::daemon
