#include "daemon/offline/session_host.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace gaitd::offline {

core::StreamInfo with_device_name(core::StreamInfo info, std::string_view configured_name) {
  if (configured_name.empty()) return info;
  const std::size_t slash = info.name.find('/');
  const std::string sensor = slash == std::string::npos ? info.name : info.name.substr(slash + 1);
  info.device = std::string(configured_name);
  info.name = info.device + "/" + sensor;
  return info;
}

void StreamTimeline::resume_at(double t) {
  if (!std::isfinite(t)) return;
  if (have_last_) {
    offset_ += t - last_t_;
    last_t_ = t;
  } else {
    resume_pending_ = true;
    resume_t_ = t;
  }
}

std::uint32_t StreamTimeline::place(core::RawSample& sample, double rate_hz) {
  std::uint32_t lost = 0;
  if (resume_pending_) {
    resume_pending_ = false;
    offset_ = resume_t_ + (rate_hz > 0.0 ? 1.0 / rate_hz : 0.0) - sample.t;
  }
  if (restarted_) {
    restarted_ = false;
    const double gap_s =
        sample.host_ns > last_host_ns_ ? static_cast<double>(sample.host_ns - last_host_ns_) * 1e-9 : 0.0;
    double step = 0.0;
    if (rate_hz > 0.0) {
      const double periods = std::max(1.0, std::round(gap_s * rate_hz));
      // More than 2³² - 1 lost samples (a week at 7 kHz) saturates the count, not the time.
      lost = static_cast<std::uint32_t>(std::min(periods - 1.0, 4294967295.0));
      step = periods / rate_hz;
    } else {
      step = std::max(gap_s, 1e-9);  // no nominal rate: the host's gap itself
    }
    offset_ = last_t_ + step - sample.t;
    sample.lost_before = lost > std::numeric_limits<std::uint32_t>::max() - sample.lost_before
                             ? std::numeric_limits<std::uint32_t>::max()
                             : sample.lost_before + lost;
  }
  sample.t += offset_;
  last_t_ = sample.t;
  last_host_ns_ = sample.host_ns;
  have_last_ = true;
  return lost;
}

void add_stats(drivers::DecodeStats& total, const drivers::DecodeStats& more) {
  total.bytes += more.bytes;
  total.frames += more.frames;
  total.data_frames += more.data_frames;
  total.samples += more.samples;
  total.bad_checksum += more.bad_checksum;
  total.bad_length += more.bad_length;
  total.resyncs += more.resyncs;
  total.rejected_bytes += more.rejected_bytes;
  total.lost_samples += more.lost_samples;
  total.device_errors += more.device_errors;
  total.unknown += more.unknown;
}

// Maps one device's session-local stream indices to global ones, and keeps what outlives a session.
struct SessionHost::DeviceSink final : drivers::SessionSink {
  SessionHost* host = nullptr;
  std::size_t device = 0;           // its index in the feed
  std::string name;                 // the device_added record's (configured) name, may be empty
  std::vector<std::size_t> global;  // local → global (SIZE_MAX until announced), of the current session
  std::vector<double> rates;        // local → nominal rate (Hz)
  const drivers::DriverFactory* factory = nullptr;
  drivers::SessionOptions options;
  bool link_ended = false;         // a device_removed: the next bytes are a new link's
  drivers::DecodeStats ended;      // of the sessions before the current one
  std::uint64_t gap_lost = 0;      // samples counted lost across reconnects (StreamTimeline)
  std::vector<std::size_t> owned;  // global streams this device announced, in order

  void on_stream(std::size_t local, const core::StreamInfo& announced) override {
    const std::size_t id = host->register_stream(with_device_name(announced, name), device);
    if (std::find(owned.begin(), owned.end(), id) == owned.end()) owned.push_back(id);
    if (global.size() <= local) {
      global.resize(local + 1, SIZE_MAX);
      rates.resize(local + 1, 0.0);
    }
    global[local] = id;
    rates[local] = announced.accel.rate_hz;
  }
  void on_sample(const core::RawSample& sample) override {
    if (sample.stream >= global.size() || global[sample.stream] == SIZE_MAX) return;
    const std::size_t id = global[sample.stream];
    core::RawSample placed = sample;
    gap_lost += host->timelines_[id].place(placed, rates[sample.stream]);
    host->sink_.on_sample(id, placed);
  }
};

SessionHost::SessionHost(StreamSink& sink) : sink_(sink) {}

std::size_t SessionHost::register_stream(const core::StreamInfo& info, std::size_t owner) {
  const auto [first, last] = by_name_.equal_range(info.name);
  for (auto it = first; it != last; ++it)
    if (owners_[it->second] == owner) return it->second;
  const std::size_t id = names_.size();
  by_name_.emplace(info.name, id);
  owners_.push_back(owner);
  names_.push_back(info.name);
  timelines_.emplace_back();
  sink_.on_stream(id, info);
  if (auto seed = pending_seeds_.find(info.name); seed != pending_seeds_.end()) {
    timelines_[id].resume_at(seed->second.t);
    sink_.on_seed(id, seed->second);
    pending_seeds_.erase(seed);
  }
  return id;
}
SessionHost::~SessionHost() = default;

drivers::Session* SessionHost::session_for(std::size_t device) {
  if (device >= devices_.size() || !devices_[device].session) return nullptr;
  DeviceSink& sink = *device_sinks_[device];
  if (sink.link_ended) {
    // The live daemon made a new driver, hence a new Session, for the link after a loss.
    sink.link_ended = false;
    add_stats(sink.ended, devices_[device].session->stats());
    sink.global.clear();
    sink.rates.clear();
    devices_[device].session = sink.factory->make_session(sink, sink.options);
    for (std::size_t id : sink.owned) timelines_[id].restart();
  }
  return devices_[device].session.get();
}

drivers::DecodeStats SessionHost::stats(std::size_t index) const {
  if (index >= devices_.size() || !devices_[index].session) return {};
  const DeviceSink& sink = *device_sinks_[index];
  drivers::DecodeStats total = sink.ended;
  add_stats(total, devices_[index].session->stats());
  total.lost_samples += sink.gap_lost;
  return total;
}

Expected<void> SessionHost::apply(const FeedRecord& record) {
  switch (record.kind) {
    case FeedRecord::Kind::kDeviceAdded: {
      const drivers::DriverFactory* factory = drivers::find_driver(record.driver);
      if (factory == nullptr) return make_error(Errc::kUnsupported, "unknown driver '" + record.driver + "'");
      if (devices_.size() <= record.device) {
        devices_.resize(record.device + 1);
        device_sinks_.resize(record.device + 1);
      }
      auto sink = std::make_unique<DeviceSink>();
      sink->host = this;
      sink->device = record.device;
      sink->name = record.name;
      sink->factory = factory;
      sink->options = record.options;
      if (const auto& before = device_sinks_[record.device]) {
        // The device announced again (a file can say anything): a new session of the same device, its
        // streams continuing their timelines as after a reconnect.
        sink->owned = before->owned;
        sink->ended = before->ended;
        sink->gap_lost = before->gap_lost;
        if (devices_[record.device].session) add_stats(sink->ended, devices_[record.device].session->stats());
        for (std::size_t id : sink->owned) timelines_[id].restart();
      }
      devices_[record.device].driver = record.driver;
      devices_[record.device].port = record.port;
      devices_[record.device].session = factory->make_session(*sink, record.options);
      device_sinks_[record.device] = std::move(sink);
      return {};
    }
    case FeedRecord::Kind::kBytesIn:
      if (drivers::Session* session = session_for(record.device)) session->on_bytes_in(record.bytes, record.host_ns);
      return {};
    case FeedRecord::Kind::kBytesOut:
      if (drivers::Session* session = session_for(record.device)) session->on_bytes_out(record.bytes);
      return {};
    case FeedRecord::Kind::kCommand:
      if (record.command.kind == core::StreamCommand::Kind::kSeed) {
        for (const std::string& name : record.streams) {
          const auto [first, last] = by_name_.equal_range(name);
          for (auto it = first; it != last; ++it) {
            timelines_[it->second].resume_at(record.seed.t);
            sink_.on_seed(it->second, record.seed);
          }
          if (first == last && pending_seeds_.size() < 4096) pending_seeds_[name] = record.seed;
        }
        return {};
      }
      for (const std::string& name : record.streams) {
        const auto [first, last] = by_name_.equal_range(name);
        for (auto it = first; it != last; ++it) sink_.on_command(it->second, record.command);
      }
      return {};
    case FeedRecord::Kind::kDeviceRemoved:
      // The link ended: its session decodes what waited for more bytes, as the live driver's did
      // (Session::finish); then its streams' open segments close with device_lost, as live, and the
      // link's next bytes go to a new session.
      if (record.device < devices_.size() && devices_[record.device].session)
        devices_[record.device].session->finish(record.host_ns);
      if (record.device < device_sinks_.size() && device_sinks_[record.device]) {
        core::StreamCommand lost;
        lost.kind = core::StreamCommand::Kind::kDeviceLost;
        lost.host_ns = record.host_ns;
        for (std::size_t id : device_sinks_[record.device]->global)
          if (id != SIZE_MAX) sink_.on_command(id, lost);
        device_sinks_[record.device]->link_ended = true;
      }
      return {};
    case FeedRecord::Kind::kStream:
      if (decoded_.size() <= record.device) decoded_.resize(record.device + 1, SIZE_MAX);
      decoded_[record.device] = register_stream(record.stream_info, kDecodedFeed);
      return {};
    case FeedRecord::Kind::kSample:
      if (record.device < decoded_.size() && decoded_[record.device] != SIZE_MAX)
        sink_.on_sample(decoded_[record.device], record.sample);
      return {};
    case FeedRecord::Kind::kOther:
      return {};
  }
  return {};
}

void SessionHost::finish(std::int64_t host_ns) {
  for (DecodedDevice& device : devices_)
    if (device.session) device.session->finish(host_ns);
  core::StreamCommand end;
  end.kind = core::StreamCommand::Kind::kEndOfInput;
  end.host_ns = host_ns;
  for (const auto& [name, id] : by_name_) sink_.on_command(id, end);
}

Error SessionHost::no_samples() const {
  std::size_t with_session = 0;
  for (const DecodedDevice& device : devices_) with_session += device.session ? 1 : 0;
  for (const DecodedDevice& device : devices_) {
    if (!device.session) continue;
    Error why = device.session->no_samples();
    if (with_session > 1) why.message = device.driver + " on " + device.port + ": " + why.message;
    return why;
  }
  return make_error(Errc::kCorrupt, "the input names no device");
}

}  // namespace gaitd::offline
