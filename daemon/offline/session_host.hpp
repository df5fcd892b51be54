#pragma once
// Decodes a Feed through the drivers' Sessions — the same decoding the live daemon does — and hands
// streams, samples and in-band commands to a StreamSink. Used by replay and offline analysis.
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "daemon/offline/feed.hpp"
#include "drivers/registry.hpp"

namespace gaitd::offline {

// A stream as the daemon names it: "<device>/<sensor>" where <device> is the configured [[device]]
// name when there is one (docs/CONFIGURATION.md), else the id the driver derived from the device.
// Used live (DeviceManager) and for captures (SessionHost, from the device_added name), so a replay
// and an offline analysis name streams as the live daemon did.
core::StreamInfo with_device_name(core::StreamInfo info, std::string_view configured_name);

// Keeps one stream's `t` increasing across the sessions of its device. A device link that ends and
// is opened again gets a new Session, whose device clock starts again at 0 (PROTOCOL.md "Times"):
// the first sample after restart() is placed after the stream's last one by the time the link was
// down on the host clock (both samples' host_ns), rounded to whole sample periods, and the periods in
// between are counted as lost (RawSample::lost_before). Rounding keeps `t` on the device's sample
// grid and makes the live daemon (which reads the host clock) and a replay (which reads the
// capture's host times, a few µs apart from the live ones) agree. Used by the DeviceManager live and
// by the SessionHost offline. Plain data: no allocation per sample.
class StreamTimeline {
 public:
  // The next sample comes from a new session of the device.
  void restart() { restarted_ = have_last_; }
  // A capture's stream_state: the live stream's last sample before it was at device time `t`. The
  // last sample placed here is that sample (the capture holds the bytes before the state's point,
  // DeviceLink::kSnapshotLeadNs), so the timeline shifts to put it at `t`, and later samples where
  // the live stream had them; with none placed yet, the next sample is put one period after `t`.
  void resume_at(double t);
  // Moves `sample` (of the current session) onto the stream's timeline. Returns the samples counted
  // as lost in the link's gap (0 except on the first sample after a restart).
  std::uint32_t place(core::RawSample& sample, double rate_hz);

 private:
  double offset_ = 0.0;  // added to the current session's t
  double last_t_ = 0.0;
  std::int64_t last_host_ns_ = 0;
  bool have_last_ = false;
  bool restarted_ = false;
  bool resume_pending_ = false;
  double resume_t_ = 0.0;
};

// Adds the counters of a session that ended to those of the ones before it.
void add_stats(drivers::DecodeStats& total, const drivers::DecodeStats& more);

class StreamSink {
 public:
  virtual ~StreamSink() = default;
  // A new stream (global index, in order of appearance across devices).
  virtual void on_stream(std::size_t stream, const core::StreamInfo& info) = 0;
  virtual void on_sample(std::size_t stream, const core::RawSample& sample) = 0;
  virtual void on_command(std::size_t stream, const core::StreamCommand& command) = 0;
  // A capture's stream_state: the stream resumes from `seed` before its next sample
  // (StreamPipeline::seed). Sinks without a pipeline ignore it.
  virtual void on_seed(std::size_t /*stream*/, const core::StreamSeed& /*seed*/) {}
};

struct DecodedDevice {
  std::string driver;
  std::string port;
  std::unique_ptr<drivers::Session> session;
};

class SessionHost {
 public:
  explicit SessionHost(StreamSink& sink);
  ~SessionHost();
  // Applies one record. Errors: unknown driver in a device-added record (names it).
  Expected<void> apply(const FeedRecord& record);
  // The feed ended: every session emits what waited for more bytes (Session::finish), as the live
  // driver does when its link ends; then every stream hears kEndOfInput (its open bout ends).
  void finish(std::int64_t host_ns);
  // Why no device gave a sample (the first device's reason, naming it when there are several).
  Error no_samples() const;
  // Every device seen, with its current session (a device_removed ends a session: the link's next
  // bytes start a new one, as a reconnect does live).
  const std::vector<DecodedDevice>& devices() const { return devices_; }
  // Decode statistics of device `index` over all its sessions.
  drivers::DecodeStats stats(std::size_t index) const;
  const std::vector<std::string>& stream_names() const { return names_; }

 private:
  struct DeviceSink;
  // The session that decodes `device`'s next bytes: a new one after its link ended.
  drivers::Session* session_for(std::size_t device);

  StreamSink& sink_;
  std::vector<DecodedDevice> devices_;
  std::vector<std::unique_ptr<DeviceSink>> device_sinks_;
  std::vector<StreamTimeline> timelines_;  // by global stream index
  // Name → global stream. Several devices can announce one name (two devices reporting the same id,
  // none named in the configuration): as live, where each device has its own pipeline, each device
  // then gets a stream of its own under that name (owners_), and a command or seed for the name goes
  // to all of them. A device's streams keep their global ids across its sessions.
  std::multimap<std::string, std::size_t> by_name_;
  std::vector<std::size_t> owners_;  // by global stream: the device that announced it (kDecodedFeed: a feed's kStream)
  std::map<std::string, core::StreamSeed> pending_seeds_;  // stream_state of a stream not announced yet
  std::vector<std::string> names_;
  std::vector<std::size_t> decoded_;  // a feed's kStream number → global stream (decoded feeds)
  static constexpr std::size_t kDecodedFeed = SIZE_MAX;
  std::size_t register_stream(const core::StreamInfo& info, std::size_t owner);
};

}  // namespace gaitd::offline
