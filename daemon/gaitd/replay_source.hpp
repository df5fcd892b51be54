#pragma once
// gaitd --replay CAPTURE --speed X|max: the capture's records, paced by their host times (speed X)
// or as fast as the pipeline takes them (max), decoded by the drivers' Sessions and pushed into the
// same pipeline engine the live daemon uses. Nothing is dropped: when a ring is full the replay
// waits. Devices appear as they did in the live session (DEVICE streaming), and are reported lost
// when the capture ends.
#include <atomic>
#include <filesystem>
#include <memory>
#include <thread>
#include <vector>

#include "core/clock.hpp"
#include "core/pipeline/engine.hpp"
#include "daemon/gaitd/device_manager.hpp"
#include "daemon/offline/capture_feed.hpp"
#include "daemon/offline/session_host.hpp"

namespace gaitd::daemon {

class ReplaySource final : public offline::StreamSink {
 public:
  // speed: 1 = as recorded, 2 = twice as fast, 0 = as fast as possible.
  static Expected<std::unique_ptr<ReplaySource>> open(const std::filesystem::path& capture, double speed,
                                                      core::PipelineEngine& engine, DeviceObserver& observer,
                                                      const core::Clock& clock);
  ~ReplaySource() override;
  void start();
  void stop();
  bool finished() const { return finished_.load(); }
  std::vector<DeviceStatus> status() const;

  void on_stream(std::size_t stream, const core::StreamInfo& info) override;
  void on_sample(std::size_t stream, const core::RawSample& sample) override;
  void on_command(std::size_t stream, const core::StreamCommand& command) override;

 private:
  ReplaySource(std::unique_ptr<offline::CaptureFeed> feed, double speed, core::PipelineEngine& engine,
               DeviceObserver& observer, const core::Clock& clock);
  void run();
  template <class Push>
  void push_blocking(Push&& push);
  void publish_device(std::size_t index);

  std::unique_ptr<offline::CaptureFeed> feed_;
  double speed_;
  core::PipelineEngine& engine_;
  DeviceObserver& observer_;
  const core::Clock& clock_;
  offline::SessionHost host_;
  std::vector<core::StreamInput*> inputs_;
  mutable std::mutex mutex_;
  std::vector<DeviceStatus> devices_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> finished_{false};
  std::thread thread_;
};

}  // namespace gaitd::daemon
